"""Oracle success detectors for the six settings (the paper's criteria), with every threshold in one place.

Each detector compares the target object's state now with its state at the start of the trajectory:

- cabinet, fridge (hinged doors): opened or closed, i.e. the door angle moved by at least
  ``DOOR_ANGLE`` radians (20 degrees) from where the trajectory found it.
- shelf (sliding panel): opened or closed, i.e. the panel slid at least ``SLIDE_DISTANCE`` metres.
- knife: lifted, i.e. its centre is at least ``KNIFE_LIFT`` above the stove top it lies on (the knife
  is 2 cm thick, so it is then clear of the surface) and it was not that high at the start.
- pan: unhooked, i.e. it hung on its peg at the start and its loop is now fully off the peg: past the
  peg's tip by ``PAN_CLEAR`` or that far from the peg's axis.
- pot: pushed (moved ``POT_PUSH`` horizontally), lifted (raised ``POT_LIFT``) or knocked over (tilted
  ``POT_TILT`` radians more than at the start).
"""

from __future__ import annotations

import numpy as np

from core.kitchen import layout

DOOR_ANGLE = 0.35
SLIDE_DISTANCE = 0.10
KNIFE_LIFT = 0.06
PAN_HOOKED = 0.03  # the loop's centre is within this of the peg's axis while it hangs
PAN_CLEAR = 0.04
POT_PUSH = 0.05
POT_LIFT = 0.05
POT_TILT = np.pi / 4

_PEG_TIP_Y = layout.PAN_PEG_BASE[1] - layout.PAN_PEG_LENGTH


def tilt(quat: np.ndarray) -> float:
    """Angle between a body's z axis and the world's z axis, in radians (quat w, x, y, z)."""
    w, x, y, _ = quat / np.linalg.norm(quat)
    z_axis_z = 1.0 - 2.0 * (x * x + y * y)
    return float(np.arccos(np.clip(z_axis_z, -1.0, 1.0)))


def _peg_offsets(pan_state: np.ndarray) -> tuple[float, float]:
    """(distance of the pan's loop centre from the peg axis, how far it is past the peg's tip in -y)."""
    position = pan_state[:3]
    radial = float(np.hypot(position[0] - layout.PAN_PEG_BASE[0], position[2] - layout.PAN_PEG_BASE[2]))
    return radial, float(_PEG_TIP_Y - position[1])


def pan_hooked(pan_state: np.ndarray) -> bool:
    """True while the pan's loop is around its peg."""
    radial, past_tip = _peg_offsets(np.asarray(pan_state, dtype=np.float64))
    return radial < PAN_HOOKED and past_tip < 0.0


def _target_slice(target: str, state: np.ndarray) -> np.ndarray:
    """The target's own entries, given either them or the whole kitchen's ``object_state``."""
    state = np.asarray(state, dtype=np.float64)
    item = layout.OBJECTS[target]
    if state.shape == (item.state_size,):
        return state
    kitchen = next(name for name, targets in layout.KITCHENS.items() if target in targets)
    start = 0
    for label in layout.KITCHENS[kitchen]:
        if label == target:
            break
        start += layout.OBJECTS[label].state_size
    total = sum(layout.OBJECTS[label].state_size for label in layout.KITCHENS[kitchen])
    assert state.shape == (total,), f"{target}: expected ({item.state_size},) or ({total},), got {state.shape}"
    return state[start:start + item.state_size]


def judge(target: str, start_state: np.ndarray, state: np.ndarray) -> dict[str, object]:
    """The oracle's verdict for ``target``: {"success": bool, "event": str | None}."""
    assert target in layout.OBJECTS, f"unknown target {target!r}"
    start, now = _target_slice(target, start_state), _target_slice(target, state)
    event: str | None = None
    if target in ("cabinet", "fridge", "shelf"):
        threshold = SLIDE_DISTANCE if target == "shelf" else DOOR_ANGLE
        moved = float(now[0] - start[0])
        if moved >= threshold:
            event = "opened"
        elif moved <= -threshold:
            event = "closed"
    elif target == "knife":
        height, start_height = now[2] - layout.STOVE_TOP_Z, start[2] - layout.STOVE_TOP_Z
        if height >= KNIFE_LIFT and start_height < KNIFE_LIFT:
            event = "lifted"
    elif target == "pan":
        radial, past_tip = _peg_offsets(now)
        if pan_hooked(start) and (radial >= PAN_CLEAR or past_tip >= PAN_CLEAR):
            event = "unhooked"
    elif target == "pot":
        if now[2] - start[2] >= POT_LIFT:
            event = "lifted"
        elif tilt(now[3:7]) - tilt(start[3:7]) >= POT_TILT:
            event = "knocked_over"
        elif np.hypot(*(now[:2] - start[:2])) >= POT_PUSH:
            event = "pushed"
    return {"success": event is not None, "event": event}
