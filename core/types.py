"""The records and protocols that core defines and storage/ and server/ implement or consume.

Tensor layout, stated once: a trajectory of T actions has T + 1 observations. ``frames[t]`` is x_t
(x_0 is the frame right after reset), ``actions[t]`` is a_t, taken at x_t and leading to x_{t+1}.
Batches handed to the models are time-major: ``(L, B, ...)``. The replay boundary
(``ReplaySource.sample``) is where arrays become time-major; nothing else transposes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

Phase = Literal["random", "explore", "goal"]


@dataclass
class Trajectory:
    """One finished trajectory, as the sampler produces it and the store keeps it.

    Shapes (T actions): frames (T+1, H, W, 3) uint8; actions (T, A) float32 in [-1, 1];
    proprio (T+1, P) float32; change (T+1, C, C) bool with change[0] all False under the x_0
    convention; change_sum (T+1,) float32 (pixels set in change[t]); object_state (T+1, K) float32;
    predicted_reward (T,) float32 or None (the planner's score of each executed step);
    events: the oracle's verdict for the target, e.g. {"success": True, "event": "opened", "step": 12};
    info: anything else worth keeping (interventions, reset target, timings).
    """

    frames: np.ndarray
    actions: np.ndarray
    proprio: np.ndarray
    change: np.ndarray
    change_sum: np.ndarray
    object_state: np.ndarray
    events: dict[str, Any] = field(default_factory=dict)
    predicted_reward: np.ndarray | None = None
    phase: Phase = "explore"
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        steps = len(self.actions)
        assert self.frames.ndim == 4 and self.frames.shape[0] == steps + 1, self.frames.shape
        assert self.frames.dtype == np.uint8, self.frames.dtype
        assert self.proprio.shape[0] == steps + 1, (self.proprio.shape, steps)
        assert self.change.shape[0] == steps + 1, (self.change.shape, steps)
        assert self.change_sum.shape == (steps + 1,), self.change_sum.shape
        assert self.object_state.shape[0] == steps + 1, (self.object_state.shape, steps)
        if self.predicted_reward is not None:
            assert self.predicted_reward.shape == (steps,), self.predicted_reward.shape

    @property
    def length(self) -> int:
        return len(self.actions)

    @property
    def success(self) -> bool:
        return bool(self.events.get("success", False))


class ReplaySink(Protocol):
    """Where the sampler puts finished trajectories (storage's TrajectoryStore implements it)."""

    def append(self, run_id: int, index: int, trajectory: Trajectory) -> int:
        """Store one trajectory atomically; ``index`` is its position in the run. Returns its id.
        Appending an (run_id, index) that already exists is an error, so resume never duplicates."""
        ...


class ReplaySource(Protocol):
    """Where the trainer reads from (storage's TrajectoryStore implements it)."""

    def count(self, run_id: int) -> int:
        """Number of stored trajectories of the run."""
        ...

    def sample(
        self, run_id: int, batch: int, length: int, rng: np.random.Generator, newest: int | None = None
    ) -> dict[str, np.ndarray]:
        """A training batch of ``batch`` sequences of ``length`` actions, time-major:
        frames (length+1, B, H, W, 3) uint8, actions (length, B, A), change (length+1, B, C, C) float32,
        proprio (length+1, B, P); drawn from the run's ``newest`` trajectories only, when given."""
        ...

    def top_by_change(self, run_id: int, n: int) -> Sequence[Trajectory]:
        """The ``n`` stored trajectories of the run with the largest sum of change (Algorithm 1's S_D)."""
        ...

    def load(self, run_id: int, index: int) -> Trajectory:
        """One stored trajectory, whole."""
        ...


ProgressCallback = Callable[[dict[str, Any]], None]
"""Called with progress events, e.g. {"kind": "trajectory", "done": 3, "total": 10, "metrics": {...}}."""


class Cancelled(Exception):
    """Raised at a safe point when a long-running loop was asked to stop."""
