"""1000 random steps in each kitchen never blow the simulation up and keep every object in the scene."""

from __future__ import annotations

import numpy as np
import pytest

STEPS = 1000


@pytest.mark.slow
@pytest.mark.parametrize("kitchen, target", [("kitchen1", "cabinet"), ("kitchen2", "fridge")])
def test_random_actions_stay_finite_and_in_the_scene(kitchen_envs, kitchen, target):
    env = kitchen_envs(kitchen, target)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for step in range(STEPS):
        if step and step % 50 == 0:
            env.reset()
        info = env.advance(rng.uniform(-1, 1, 7).astype(np.float32))
        assert np.all(np.isfinite(env.data.qpos)) and np.all(np.isfinite(env.data.qvel)), step
        for index, item in enumerate(env.objects.layouts):
            if item.kind == "free":
                position = env.data.qpos[env.objects.qpos_slices[index]][:3]
                assert position[2] > -0.05 and np.all(np.abs(position[:2]) < 3.0), (step, item.label, position)
    assert env.divergences == 0
    assert np.all(np.abs(env.data.qvel) < 100.0)
    assert info["t"] == STEPS % 50 or info["t"] == 50
