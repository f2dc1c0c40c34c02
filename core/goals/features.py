"""Goal features phi: the extractor registry and the built-in extractors (tcn, change, world_model, pixels).

phi maps frames to vectors in which Eq. (gc-policy)'s nearest neighbour is taken (``knn.py``).
Three extractors ship with the lab:

- ``"tcn"``: ``TimeContrastiveEncoder`` in ``contrastive.py``, a small conv encoder
  trained self-supervised (R3M-like time-contrastive objective with augmentation) on a random-play
  dataset of the kitchen (``playdata.py``: the same for every method, so no method's data shapes
  phi), cached per kitchen under ``$ALAN_DATA/features/<kitchen>.pt`` with that dataset's provenance
  (retrained when it differs). A run's own frames are only searched by kNN, never trained on.
- ``"change"`` (the default, docs/science.md §36): ``ChangeFeatures``, the lab's environment-change image c = f_c(x, x_start) (the robot masked out
  by the segmenter, 32x32 binary), so a frame is compared with the goal by what has moved since a trajectory's
  start, not by where the arm is. A trajectory's frames are measured against its first (the stored c_t), the goal
  against the frame a trial starts from (``extractor.RelativeExtractor``). Nothing in it is learned from a
  method's data (docs/science.md §36).
- ``"world_model"``: ``WorldModelEmbedding``, the run's world model's encoder embedding of a frame.
- ``"pixels"``: ``PixelFeatures``, downsampled raw pixels (the weakest baseline, needs no training).

Plugging in another extractor (for example R3M with weights you have on disk)::

    from core.goals import ExtractorContext, register_extractor

    class R3MFeatures:
        name = "r3m"
        def __init__(self, weights_path, device):
            from r3m import load_r3m_from_path          # your own loader, no hub download
            self.model = load_r3m_from_path(weights_path).to(device).eval()
            self.device = device
        def fit(self, trajectories):                     # pretrained: nothing to fit
            pass
        def embed(self, frames):                          # (N, H, W, 3) uint8 -> (N, D) float32
            with torch.no_grad():
                x = torch.as_tensor(frames, device=self.device).permute(0, 3, 1, 2).float()
                return self.model(x).cpu().numpy().astype(np.float32)

    register_extractor("r3m", lambda context: R3MFeatures("/models/r3m.pt", context.device))

An extractor speaks ``FeatureExtractor`` and its factory takes an ``ExtractorContext`` (both in
``extractor.py``). Import the module that registers it before the lab starts (for example from a
``sitecustomize`` or your own entry point); then ``alan reach --features r3m`` and the server's reach job use it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from core.goals.contrastive import CachedTimeContrastive
from core.goals.extractor import ExtractorContext, FeatureExtractor, frames_to_tensor
from core.types import Trajectory

ExtractorFactory = Callable[[ExtractorContext], FeatureExtractor]
_REGISTRY: dict[str, ExtractorFactory] = {}


def register_extractor(name: str, factory: ExtractorFactory) -> None:
    """Make ``factory`` available as extractor ``name`` (re-registering a name replaces it)."""
    _REGISTRY[name] = factory


def extractor_names() -> tuple[str, ...]:
    """The registered extractor names."""
    return tuple(sorted(_REGISTRY))


def make_extractor(name: str, context: ExtractorContext) -> FeatureExtractor:
    """Build the registered extractor ``name``."""
    if name not in _REGISTRY:
        raise KeyError(f"unknown feature extractor {name!r}; registered: {', '.join(extractor_names())}")
    return _REGISTRY[name](context)


class PixelFeatures:
    """Downsampled raw pixels, centred per image: the baseline phi that needs no training."""

    name = "pixels"

    def __init__(self, size: int = 16, device: torch.device | None = None) -> None:
        self.size = size
        self.device = device or torch.device("cpu")

    def fit(self, trajectories: Sequence[np.ndarray]) -> None:
        """Nothing to learn."""

    def embed(self, frames: np.ndarray) -> np.ndarray:
        images = frames_to_tensor(frames, self.size, self.device)
        flat = images.flatten(1)
        return (flat - flat.mean(dim=1, keepdim=True)).cpu().numpy().astype(np.float32)


class ChangeFeatures:
    """phi from the environment-change metric: each frame's change image against a start frame, flattened and
    scaled to unit length (a frame with no change stays 0), so the L2 distance between two is sqrt(2 - 2 cos):
    what matters is how much of the change is the same, not how much there is. Unscaled, a frame that changed
    nothing (distance sqrt(|c_g|)) beats one that made the goal's change and more, such as a door opened wider or
    seen past another arm pose (docs/science.md §36).

    ``labeller`` is the run's f_c (``RunContext.labeller``: (T+1, H, W, 3) uint8 -> (T+1, C, C) bool against
    the first frame). ``embed`` measures a trajectory's frames against its first, as the lab stores c_t;
    ``embed_goal`` measures the goal against the frame a trial starts from. With ``stored_change`` (the labeller
    is the f_c that labelled the searched trajectories, as the registry's ``change`` is given it),
    ``embed_trajectory`` reads a stored trajectory's c_t instead of running the segmenter over its frames again
    (most of a retrieval's time: one segmenter pass per frame searched).
    """

    name = "change"

    def __init__(self, labeller: Callable[[np.ndarray], np.ndarray], stored_change: bool = False) -> None:
        self.labeller = labeller
        self.stored_change = stored_change

    def fit(self, trajectories: Sequence[np.ndarray]) -> None:
        """f_c has nothing to learn from the run (its segmenter is the lab's)."""

    def embed(self, frames: np.ndarray) -> np.ndarray:
        assert frames.ndim == 4 and frames.dtype == np.uint8, (frames.shape, frames.dtype)
        change = np.asarray(self.labeller(frames))
        assert change.ndim == 3 and len(change) == len(frames), (change.shape, frames.shape)
        return _unit(change.reshape(len(frames), -1).astype(np.float32))

    def embed_trajectory(self, trajectory: Trajectory) -> np.ndarray:
        """``embed(trajectory.frames)``, from the trajectory's stored c_t when ``stored_change``."""
        if not self.stored_change:
            return self.embed(trajectory.frames)
        change = np.asarray(trajectory.change, dtype=bool)
        assert change.ndim == 3 and len(change) == len(trajectory.frames), (change.shape, trajectory.frames.shape)
        return _unit(change.reshape(len(change), -1).astype(np.float32))

    def goal_change(self, goal: np.ndarray, start: np.ndarray) -> np.ndarray:
        """f_c(x_g, x_start), (C, C) bool: the cells ``embed_goal`` compares (the dashboard shows them)."""
        assert goal.shape == start.shape and goal.ndim == 3, (goal.shape, start.shape)
        return np.asarray(self.labeller(np.stack([start, goal]))[1], dtype=bool)

    def embed_goal(self, goal: np.ndarray, start: np.ndarray) -> np.ndarray:
        return _unit(self.goal_change(goal, start).reshape(1, -1).astype(np.float32))[0]


def measure_goal_change(image: np.ndarray, kitchen: str, target: str, start_seed: int, segmenter: Any) -> np.ndarray:
    """What ``change`` compares for a goal image, (C, C) bool: f_c of ``image`` (H, W, 3 uint8) against the frame of
    the seeded reset ``start_seed`` of ``kitchen`` (at the image's size), with ``segmenter`` and the default
    ChangeConfig (every preset's)."""
    from core.change import change_images
    from core.kitchen import AlanKitchenEnv

    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=image.shape[0])
    try:
        start, _ = env.reset(seed=start_seed)
    finally:
        env.close()
    features = ChangeFeatures(lambda frames: change_images(frames, segmenter, reference="first"))
    return features.goal_change(image, np.asarray(start))


def _unit(flat: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length; an all-zero row stays zero."""
    norms = np.linalg.norm(flat, axis=1, keepdims=True)
    return np.divide(flat, norms, out=np.zeros_like(flat), where=norms > 0)


class WorldModelEmbedding:
    """phi from the run's world model: its image encoder's embedding h = enc(x) of each frame (the
    space in which ``reach.py`` also measures the distance of imagined states to the goal)."""

    name = "world_model"

    def __init__(self, world_model: Any, batch: int = 64) -> None:
        self.world_model = world_model
        self.batch = batch

    def fit(self, trajectories: Sequence[np.ndarray]) -> None:
        """The world model was trained by the exploration run; nothing more to fit."""

    @torch.no_grad()
    def embed(self, frames: np.ndarray) -> np.ndarray:
        assert frames.ndim == 4 and frames.dtype == np.uint8, (frames.shape, frames.dtype)
        parts = [self._embed_batch(frames[start : start + self.batch]) for start in range(0, len(frames), self.batch)]
        return np.concatenate(parts, axis=0)

    def _embed_batch(self, frames: np.ndarray) -> np.ndarray:
        embeds = self.world_model.encode(torch.tensor(frames, device=self.world_model.device))
        assert embeds.shape[0] == len(frames), (embeds.shape, len(frames))
        return embeds.float().cpu().numpy().astype(np.float32)


def _tcn_factory(context: ExtractorContext) -> FeatureExtractor:
    return CachedTimeContrastive(context)


def _change_factory(context: ExtractorContext) -> FeatureExtractor:
    if context.labeller is None:
        raise ValueError("the 'change' extractor needs the run's f_c (ExtractorContext.labeller)")
    return ChangeFeatures(context.labeller, stored_change=True)


def _world_model_factory(context: ExtractorContext) -> FeatureExtractor:
    if context.world_model is None:
        raise ValueError("the 'world_model' extractor needs the run's world model")
    return WorldModelEmbedding(context.world_model)


register_extractor("tcn", _tcn_factory)
register_extractor("change", _change_factory)
register_extractor("world_model", _world_model_factory)
register_extractor("pixels", lambda context: PixelFeatures(device=context.device))
