"""Synthetic exploration data for the goal tests: a 'robot' square wandering over a scene in which a
'door' bar opens by a trajectory-specific amount, so frames differ in both robot and object state."""

from __future__ import annotations

import numpy as np


def synthetic_trajectories(count: int, steps: int, size: int = 48, seed: int = 0) -> list[np.ndarray]:
    """``count`` trajectories of ``steps`` actions: (steps+1, size, size, 3) uint8 frames each."""
    rng = np.random.default_rng(seed)
    trajectories = []
    for _ in range(count):
        frames = np.empty((steps + 1, size, size, 3), dtype=np.uint8)
        frames[:] = (96, 88, 80)
        start = rng.uniform(0.2 * size, 0.8 * size, 2)
        velocity = rng.uniform(-0.04 * size, 0.04 * size, 2)
        opening = rng.uniform(0.0, 0.6 * size / steps)
        for t in range(steps + 1):
            y, x = np.clip(start + velocity * t, 4, size - 5).astype(int)
            frames[t, 2:10, 2 : 4 + int(opening * t)] = (60, 190, 70)
            frames[t, y - 4 : y + 4, x - 4 : x + 4] = (220, 50, 40)
        trajectories.append(frames)
    return trajectories


def perturb(frame: np.ndarray, seed: int = 0) -> np.ndarray:
    """The frame shifted by one pixel, brightened a little, with pixel noise: a 'new photo' of the state."""
    rng = np.random.default_rng(seed)
    shifted = np.roll(frame, shift=(1, -1), axis=(0, 1)).astype(np.float32) * 1.05
    noisy = shifted + rng.normal(0.0, 6.0, frame.shape)
    return np.clip(noisy, 0, 255).astype(np.uint8)
