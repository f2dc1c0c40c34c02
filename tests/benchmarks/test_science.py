"""benchmarks/science.py: the contact detector sees the arm touching the target, and the random-action
statistics are consistent with themselves."""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from benchmarks import science  # noqa: E402
from core.kitchen import AlanKitchenEnv  # noqa: E402
from core.kitchen.experts import expert_policy  # noqa: E402


def test_contact_is_seen_when_the_expert_grasps_the_cabinet_handle():
    env = AlanKitchenEnv("kitchen1", "cabinet", image_size=32)
    env.reset(seed=0)
    geoms = science.target_geoms(env, "cabinet")
    robot = set(env.objects.robot_geoms.tolist())
    assert not science.touches(env, geoms, robot), "the reset must not start in contact"
    policy, touched = expert_policy(env), False
    info = {}
    for _ in range(6):
        info = env.advance(policy(None, info))
        touched = touched or science.touches(env, geoms, robot)
    assert touched


def test_random_statistics_are_bounded_by_the_trajectory_count():
    stats = science.measure("kitchen2", "shelf", trajectories=2, episode_length=4)
    assert stats.trajectories == 2
    assert 0 <= stats.successes == sum(stats.events.values()) <= 2
    assert 0 <= stats.contact_trajectories <= 2
    assert 0.0 < stats.start_distance < 0.2 and np.isfinite(stats.median_closest)
    assert stats.median_closest <= stats.start_distance + 1e-6
