"""Goal capture: the scripted expert puts the object in its goal state and the oracle agrees."""

from __future__ import annotations

import numpy as np
import pytest

from core.goals import capture_goal
from core.kitchen.oracle import judge

pytestmark = pytest.mark.slow


# The cabinet is captured through `alan reach --goal capture`. The fridge at the default settings is the case whose
# expert swings the door past the threshold and back within the settling steps (docs/science.md §34): the goal is
# the last state where the door was open, not the state after it swung back (0.21 rad, which the oracle calls shut).
@pytest.mark.parametrize(("kitchen", "target", "size", "settle"), [("kitchen1", "knife", 32, 2),
                                                                   ("kitchen2", "fridge", 128, 5)])
def test_a_captured_goal_shows_the_object_in_its_goal_state(kitchen, target, size, settle):
    capture = capture_goal(kitchen, target, image_size=size, seed=0, settle_steps=settle)
    goal = capture.goal
    assert goal.source == "captured" and goal.target == target and goal.kitchen == kitchen
    assert goal.image.shape == (size, size, 3) and goal.image.dtype == np.uint8
    assert goal.image.std() > 0, "the policy camera rendered the scene"
    assert capture.event == {"cabinet": "opened", "fridge": "opened", "knife": "lifted"}[target]
    assert capture.sim_state.ndim == 1 and capture.steps >= 1

    from core.kitchen import AlanKitchenEnv

    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=size, episode_length=5)
    try:
        _, info = env.reset(seed=0)
        verdict = judge(target, info["object_state"], goal.object_state)
        assert verdict == {"success": True, "event": capture.event}, "the oracle says the goal holds"
        env.set_state(capture.sim_state)
        np.testing.assert_allclose(env.render_camera(env.policy_camera, size=size)["rgb"], goal.image, atol=2)
    finally:
        env.close()
