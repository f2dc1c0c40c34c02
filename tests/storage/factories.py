"""Small factories of storage test data: synthetic trajectories with a known structure."""

from __future__ import annotations

import numpy as np

from core.types import Trajectory


def make_trajectory(
    rng: np.random.Generator,
    steps: int = 5,
    size: int = 16,
    change_size: int = 8,
    success: bool = False,
    phase: str = "explore",
    with_reward: bool = True,
) -> Trajectory:
    """A trajectory of ``steps`` actions with random frames and change images (change[0] all False)."""
    change = rng.random((steps + 1, change_size, change_size)) < 0.2
    change[0] = False
    return Trajectory(
        frames=rng.integers(0, 256, (steps + 1, size, size, 3), dtype=np.uint8),
        actions=rng.uniform(-1, 1, (steps, 7)).astype(np.float32),
        proprio=rng.normal(size=(steps + 1, 9)).astype(np.float32),
        change=change,
        change_sum=change.sum(axis=(1, 2)).astype(np.float32),
        object_state=rng.normal(size=(steps + 1, 3)).astype(np.float32),
        events={
            "success": np.bool_(success),
            "event": "opened" if success else None,
            "step": np.int64(steps),
        },
        predicted_reward=rng.normal(size=steps).astype(np.float32) if with_reward else None,
        phase=phase,
        info={"interventions": np.int64(1), "reset_target": np.array([0.1, 0.2, 0.3])},
    )
