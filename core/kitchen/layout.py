"""Where everything stands in the two kitchens: furniture placement, authored objects, cameras, workspace."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KITCHENS: dict[str, tuple[str, ...]] = {
    "kitchen1": ("cabinet", "knife", "pan"),
    "kitchen2": ("shelf", "pot", "fridge"),
}
"""Kitchen name -> its three target objects, in object-state order."""

# World frame: z up, the robot stands at the origin (base 1.8 m up, on its pedestal) facing +y.
ROBOT_BASE = np.array([0.0, 0.0, 1.8])
STOVE_TOP_Z = 1.615  # top of the oven's collision box, where the knife and pot rest
COUNTER_TOP_Z = 1.60  # the L-shaped marble counter on the left

# Workspace of the end effector (world frame, metres); actions are clipped to it.
WORKSPACE_LOW = np.array([-0.75, 0.05, 1.625])
WORKSPACE_HIGH = np.array([0.55, 0.85, 2.55])

# Home joint configuration of the Panda (gripper 0.4 m above the stove, pointing down).
HOME_QPOS = np.array([0.076, -0.17, -0.077, -2.638, -0.021, 0.898, 0.016])


@dataclass(frozen=True)
class ObjectLayout:
    """One target object: its kind, the MuJoCo names that carry its state, and its prior part.

    kind: "hinge" (a door, state = joint angle), "slide" (a panel, state = position) or "free"
    (a body, state = position and quaternion). ``body`` names the moving body (its subtree is the
    object's mask); ``prior_geoms`` names the geoms of the part the reset aims at (a handle's bar for
    the doors and the pan, the knife's handle, the pot's lid).
    """

    label: str
    kind: str
    body: str
    joint: str
    prior_geoms: tuple[str, ...]
    standoff: tuple[float, float, float]
    reset_orientation: str

    @property
    def state_size(self) -> int:
        return 7 if self.kind == "free" else 1


OBJECTS: dict[str, ObjectLayout] = {
    "cabinet": ObjectLayout(
        "cabinet", "hinge", "hingerightdoor", "right_hinge_cabinet", ("cabinet_handle",), (0.0, -0.045, 0.0), "forward"
    ),
    "knife": ObjectLayout("knife", "free", "knife", "knife", ("knife_handle",), (0.0, 0.0, 0.05), "down"),
    "pan": ObjectLayout("pan", "free", "pan", "pan", ("pan_handle",), (0.0, -0.045, 0.0), "forward"),
    "shelf": ObjectLayout("shelf", "slide", "slidelink", "slide_cabinet", ("shelf_handle",), (-0.06, -0.045, 0.0), "forward"),
    "pot": ObjectLayout("pot", "free", "pot", "pot", ("pot_lid", "pot_knob"), (0.0, -0.11, -0.06), "down"),
    "fridge": ObjectLayout("fridge", "hinge", "fridge_door", "fridge_door", ("fridge_handle",), (0.0, -0.06, 0.0), "forward"),
}

MOVED_TOLERANCE: dict[str, float] = {"hinge": 0.02, "slide": 0.01, "free": 0.01}
"""How far an object's state must move over a trajectory to count as moved, by kind (radians for a door,
metres for a panel or a free body): a nudge the change image can see, above the settling of a resting body."""


def motion(label: str, start: np.ndarray, now: np.ndarray) -> float:
    """How far one object's state (its part of ``object_state``) moved from ``start``: a door's angle or a panel's
    travel, or a free body's displacement in metres."""
    if OBJECTS[label].kind == "free":
        return float(np.linalg.norm(now[:3] - start[:3]))
    return float(abs(now[0] - start[0]))


def object_parts(kitchen: str, object_states: np.ndarray) -> dict[str, np.ndarray]:
    """A trajectory's (T+1, K) object states split per object: label -> (T+1, state_size), in the kitchen's order."""
    states = np.asarray(object_states)
    sizes = [OBJECTS[label].state_size for label in KITCHENS[kitchen]]
    if states.ndim != 2 or states.shape[1] != sum(sizes):
        raise ValueError(f"{kitchen}'s object states are (T+1, {sum(sizes)}), got {states.shape}")
    offsets = np.cumsum([0, *sizes])
    return {label: states[:, offsets[n]:offsets[n + 1]] for n, label in enumerate(KITCHENS[kitchen])}


def object_motions(kitchen: str, object_states: np.ndarray) -> dict[str, float]:
    """Each object's largest ``motion`` over a trajectory's (T+1, K) object states, from the first (no model
    needed: stored trajectories are read the same way)."""
    return {label: max(motion(label, part[0], now) for now in part)
            for label, part in object_parts(kitchen, object_states).items()}


def moved(label: str, motion: float) -> bool:
    """Whether a motion from ``object_motions`` counts as the object having moved (``MOVED_TOLERANCE``)."""
    return motion > MOVED_TOLERANCE[OBJECTS[label].kind]


# Authored fixtures (world frame).
KNIFE_POSE = (np.array([0.0, 0.34, STOVE_TOP_Z + 0.0131]), np.array([1.0, 0.0, 0.0, 0.0]))
PAN_PEG_BASE = np.array([0.34, 0.70, 2.05])  # the pan stand's peg leaves the post here, pointing -y
PAN_PEG_LENGTH = 0.09
PAN_LOOP_HALF = 0.028  # inner half-size of the pan's hanging loop
# The loop's top bar rests on the peg (radius 8 mm).
PAN_HOOK_POSE = (np.array([0.34, 0.655, 2.05 + 0.008 - PAN_LOOP_HALF]), np.array([1.0, 0.0, 0.0, 0.0]))
POT_POSE = (np.array([0.236, 0.36, STOVE_TOP_Z + 0.055]), np.array([1.0, 0.0, 0.0, 0.0]))
FRIDGE_HINGE = np.array([-1.15, 0.435, 1.61])  # hinge axis foot; the door faces -y and spans x from -1.15 to -0.6
FRIDGE_SIZE = (0.55, 0.5, 0.8)  # width (x), depth (y), height

# Stock furniture placement, in the stock kitchen's "desk" frame (it sits at (-0.1, 0.75, 0)).
CABINET_POS = (-0.2, 0.2, 2.35)
SHELF_POS = (0.45, 0.2, 2.25)


@dataclass(frozen=True)
class CameraLayout:
    """A fixed camera: where it is, the point it looks at and its vertical field of view."""

    name: str
    pos: tuple[float, float, float]
    lookat: tuple[float, float, float]
    fovy: float = 58.0


CAMERAS: dict[str, tuple[CameraLayout, CameraLayout]] = {
    "kitchen1": (
        CameraLayout("left", (-1.0, -0.15, 2.75), (0.05, 0.5, 1.9)),
        CameraLayout("right", (1.0, -0.25, 2.7), (-0.1, 0.5, 1.95)),
    ),
    "kitchen2": (
        CameraLayout("left", (-0.95, -0.2, 2.9), (0.05, 0.5, 1.85)),
        CameraLayout("right", (1.1, -0.45, 2.85), (-0.25, 0.5, 1.95)),
    ),
}
