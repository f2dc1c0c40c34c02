"""Each setting is feasible: the scripted expert succeeds, and hovering near the object does not count."""

from __future__ import annotations

import numpy as np
import pytest

from core.kitchen.experts import expert_policy

from .conftest import SETTINGS

SEEDS = 10


def expert_episode(env, seed: int) -> dict:
    observation, info = env.reset(seed=seed)
    policy = expert_policy(env)
    for _ in range(env.episode_length):
        info = env.advance(policy(observation, info))  # the expert reads state, not pixels
        if info["events"]["success"]:
            break
    return info["events"]


@pytest.mark.parametrize("kitchen, target", SETTINGS)
def test_expert_succeeds_within_the_episode(kitchen_envs, kitchen, target):
    env = kitchen_envs(kitchen, target)
    events = [expert_episode(env, seed) for seed in range(SEEDS)]
    successes = [event for event in events if event["success"]]
    assert len(successes) >= 9, events
    assert all(event["step"] <= env.episode_length for event in successes)


@pytest.mark.parametrize("kitchen, target", SETTINGS)
def test_moving_about_near_the_object_is_not_a_success(kitchen_envs, kitchen, target):
    env = kitchen_envs(kitchen, target)
    _, info = env.reset(seed=0)
    centre = info["reset_target"]
    for step in range(12):
        angle = step * np.pi / 3
        waypoint = centre + 0.03 * np.array([np.cos(angle), 0.0, np.sin(angle)])
        action = np.zeros(7, dtype=np.float32)
        action[:3] = np.clip((waypoint - env.ee_position()) / 0.05, -1, 1)
        action[6] = -1.0 if step % 4 else 1.0  # and work the gripper now and then
        info = env.advance(action)
    assert not info["events"]["success"], info["events"]
