"""Goal capture: the scripted expert puts the object in its goal state and the oracle agrees."""

from __future__ import annotations

import numpy as np
import pytest

from core.goals import capture_goal
from core.kitchen.oracle import judge

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("target", ["knife"])  # the cabinet is captured through `alan reach --goal capture`
def test_a_captured_goal_shows_the_object_in_its_goal_state(target):
    capture = capture_goal("kitchen1", target, image_size=32, seed=0, settle_steps=2)
    goal = capture.goal
    assert goal.source == "captured" and goal.target == target and goal.kitchen == "kitchen1"
    assert goal.image.shape == (32, 32, 3) and goal.image.dtype == np.uint8
    assert goal.image.std() > 0, "the policy camera rendered the scene"
    assert capture.event == {"cabinet": "opened", "knife": "lifted"}[target]
    assert capture.sim_state.ndim == 1 and capture.steps >= 1

    from core.kitchen import AlanKitchenEnv

    env = AlanKitchenEnv(kitchen="kitchen1", target=target, image_size=32, episode_length=5)
    try:
        _, info = env.reset(seed=0)
        verdict = judge(target, info["object_state"], goal.object_state)
        assert verdict == {"success": True, "event": capture.event}, "the oracle says the goal holds"
        env.set_state(capture.sim_state)
        np.testing.assert_allclose(env.render_camera(env.policy_camera, size=32)["rgb"], goal.image, atol=2)
    finally:
        env.close()
