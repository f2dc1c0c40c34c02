"""collect_trajectory's grasp instrumentation: a hold (commanded shut in contact) against a pinch (the fingers
stopped apart by the part), the difference docs/science.md §31 needed to tell grasps from pressing."""

from __future__ import annotations

import numpy as np
import pytest

from core.explore.rollout import PINCH_WIDTH, collect_trajectory, pinched
from core.kitchen import AlanKitchenEnv
from core.kitchen.env import PROPRIO_NAMES
from core.kitchen.experts import expert_policy


class _Scripted:
    def __init__(self, act):
        self._act, self.t = act, 0

    def begin(self, observation, info):
        self.t = 0

    def act(self, observation, info):
        self.t += 1
        return np.asarray(self._act(self.t, info), np.float32), None

    def metrics(self):
        return {}


def _no_change(frames):
    return np.zeros((frames.shape[0], 8, 8), bool)


@pytest.fixture(scope="module")
def knife():
    env = AlanKitchenEnv("kitchen1", "knife", image_size=32)
    yield env
    env.close()


def test_the_experts_grasp_is_a_pinch_and_closed_fingers_pressed_onto_the_knife_are_not(knife):
    policy = expert_policy(knife)
    expert = _Scripted(lambda t, info: policy(None, info))
    grasped, _ = collect_trajectory(knife, expert, _no_change, "explore", seed=0)
    assert grasped.success and grasped.info["grasp_pinch"] >= 10
    assert grasped.info["grasp_pinch"] <= grasped.info["grasp_hold"]
    # Shut the fingers in the air, then press them down onto the knife: held in contact, never around it.
    press = _Scripted(lambda t, info: [0, 0, 1.0 if t <= 3 else -1.0, 0, 0, 0, 1.0])
    pressed, _ = collect_trajectory(knife, press, _no_change, "explore", seed=0)
    assert pressed.info["grasp_hold"] >= 10 and pressed.info["grasp_pinch"] <= 2, pressed.info
    assert not pressed.success


def test_a_pinch_reads_the_gripper_width():
    proprio = np.zeros(len(PROPRIO_NAMES), np.float32)
    width = PROPRIO_NAMES.index("gripper_width")
    proprio[width] = 0.024  # about the knife's handle
    assert pinched(proprio)
    proprio[width] = PINCH_WIDTH / 2
    assert not pinched(proprio)
