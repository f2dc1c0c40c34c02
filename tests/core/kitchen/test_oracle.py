"""The oracle detectors on hand-made states: each fires on its event and stays quiet otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from core.kitchen import layout, oracle


def free_state(position, quat=(1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array([*position, *quat], dtype=np.float32)


@pytest.mark.parametrize("target, threshold", [("cabinet", oracle.DOOR_ANGLE), ("fridge", oracle.DOOR_ANGLE),
                                               ("shelf", oracle.SLIDE_DISTANCE)])
def test_doors_open_close_and_small_moves(target, threshold):
    closed, half = np.array([0.0]), np.array([threshold * 0.6])
    assert oracle.judge(target, closed, closed + threshold * 1.1) == {"success": True, "event": "opened"}
    assert oracle.judge(target, closed + 1.5 * threshold, closed + 0.2 * threshold)["event"] == "closed"
    assert oracle.judge(target, closed, half) == {"success": False, "event": None}
    assert oracle.judge(target, half, closed)["success"] is False


def test_knife_lifted_only_when_clear_of_the_counter():
    resting = free_state(layout.KNIFE_POSE[0])
    raised = resting.copy()
    raised[2] = layout.STOVE_TOP_Z + oracle.KNIFE_LIFT + 0.01
    nudged = resting.copy()
    nudged[:2] += 0.1
    nudged[2] += 0.02
    assert oracle.judge("knife", resting, raised)["event"] == "lifted"
    assert not oracle.judge("knife", resting, nudged)["success"]
    assert not oracle.judge("knife", raised, raised)["success"], "already up at the start"


def test_pan_unhooked_needs_it_fully_off_the_peg():
    hanging = free_state(layout.PAN_HOOK_POSE[0])
    assert oracle.pan_hooked(hanging)
    lifted_a_little = hanging.copy()
    lifted_a_little[2] += 0.02
    off = hanging.copy()
    off[1] -= 0.15
    assert not oracle.judge("pan", hanging, lifted_a_little)["success"]
    assert oracle.judge("pan", hanging, off)["event"] == "unhooked"
    assert not oracle.judge("pan", off, off)["success"], "it was not on the peg at the start"


def test_pot_pushed_lifted_knocked_over():
    upright = free_state(layout.POT_POSE[0])
    pushed = upright.copy()
    pushed[1] += oracle.POT_PUSH + 0.01
    lifted = upright.copy()
    lifted[2] += oracle.POT_LIFT + 0.01
    tipped = upright.copy()
    tipped[3:7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # 90 degrees about x
    jiggled = upright.copy()
    jiggled[:2] += 0.02
    assert oracle.judge("pot", upright, pushed)["event"] == "pushed"
    assert oracle.judge("pot", upright, lifted)["event"] == "lifted"
    assert oracle.judge("pot", upright, tipped)["event"] == "knocked_over"
    assert not oracle.judge("pot", upright, jiggled)["success"]


def test_judge_accepts_the_whole_kitchen_state():
    start = np.zeros(15, dtype=np.float32)
    start[1:8] = free_state(layout.KNIFE_POSE[0])
    start[8:15] = free_state(layout.PAN_HOOK_POSE[0])
    opened = start.copy()
    opened[0] = 0.5
    assert oracle.judge("cabinet", start, opened)["event"] == "opened"
    assert not oracle.judge("knife", start, opened)["success"]
    with pytest.raises(AssertionError):
        oracle.judge("cabinet", np.zeros(4), np.zeros(4))
