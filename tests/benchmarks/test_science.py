"""benchmarks/science.py: the random-action statistics are consistent with themselves."""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from benchmarks import science  # noqa: E402


def test_random_statistics_are_bounded_by_the_trajectory_count():
    stats = science.measure("kitchen2", "shelf", trajectories=2, episode_length=4)
    assert stats.trajectories == 2
    assert 0 <= stats.successes == sum(stats.events.values()) <= 2
    assert 0 <= stats.contact_trajectories <= 2
    assert 0.0 < stats.start_distance < 0.2 and np.isfinite(stats.median_closest)
    assert stats.median_closest <= stats.start_distance + 1e-6
