"""What a goal-feature extractor phi is (``FeatureExtractor``), what its factory is given, and frame conversion."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch
import torch.nn.functional as F


@runtime_checkable
class FeatureExtractor(Protocol):
    """Maps frames to goal features; ``fit`` is given the run's exploration data before it is searched
    (a no-op when pretrained; the built-in ``tcn`` ignores it too and trains on method-neutral data)."""

    name: str

    def fit(self, trajectories: Sequence[np.ndarray]) -> None:
        """Adapt to the exploration data: one (T+1, H, W, 3) uint8 array per trajectory."""
        ...

    def embed(self, frames: np.ndarray) -> np.ndarray:
        """(N, H, W, 3) uint8 frames -> (N, D) float32 features."""
        ...


@runtime_checkable
class RelativeExtractor(FeatureExtractor, Protocol):
    """A phi that measures a frame against a start frame rather than on its own (``change``): ``embed`` takes one
    trajectory's frames and measures each against the first; the goal is measured against the trial's start."""

    def embed_goal(self, goal: np.ndarray, start: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 goal image and the (H, W, 3) uint8 frame a trial starts from -> (D,) float32."""
        ...


@runtime_checkable
class TrajectoryExtractor(FeatureExtractor, Protocol):
    """A phi that can embed a stored trajectory from what the store already holds instead of from its frames
    (``change``: the c_t that the run's f_c computed when the trajectory was collected)."""

    def embed_trajectory(self, trajectory: Any) -> np.ndarray:
        """A ``core.types.Trajectory`` -> (T+1, D) float32, what ``embed(trajectory.frames)`` would give."""
        ...


def embed_trajectory(extractor: FeatureExtractor, trajectory: Any) -> np.ndarray:
    """phi of every frame of a stored trajectory: from what the store holds where the extractor can use it."""
    if isinstance(extractor, TrajectoryExtractor):
        return extractor.embed_trajectory(trajectory)
    return extractor.embed(trajectory.frames)


def embed_goal(extractor: FeatureExtractor, goal: np.ndarray, start: Callable[[], np.ndarray]) -> np.ndarray:
    """phi(x_g): frame-wise extractors embed the goal alone; a ``RelativeExtractor`` measures it against
    ``start()`` (called only then: rendering a start frame costs a reset)."""
    if isinstance(extractor, RelativeExtractor):
        return extractor.embed_goal(goal, start())
    return extractor.embed(goal[None])[0]


@dataclass(frozen=True)
class ExtractorContext:
    """What a factory may use to build an extractor: the kitchen (for per-kitchen caches), the data
    directory, the device, the run's world model (None when the run has none), a progress callback,
    a ``should_stop`` poll for long fits (raise ``core.types.Cancelled`` when it turns true) and the
    run's f_c (``labeller``: one trajectory's frames -> its change images against the first, the f_c that labelled
    the trajectories to be searched, so that their stored c_t are its output; None when the caller has none)."""

    kitchen: str
    data_dir: Path
    device: torch.device
    world_model: Any = None
    progress: Callable[[dict[str, Any]], None] | None = None
    should_stop: Callable[[], bool] | None = None
    labeller: Callable[[np.ndarray], np.ndarray] | None = None


def frames_to_tensor(frames: np.ndarray, size: int, device: torch.device) -> torch.Tensor:
    """(N, H, W, 3) uint8 -> (N, 3, size, size) float32 in [0, 1], area-resized."""
    assert frames.ndim == 4 and frames.shape[-1] == 3, frames.shape
    assert frames.dtype == np.uint8, frames.dtype
    images = torch.tensor(frames, device=device).permute(0, 3, 1, 2).float() / 255.0
    if images.shape[-2:] != (size, size):
        images = F.interpolate(images, size=(size, size), mode="area")
    return images
