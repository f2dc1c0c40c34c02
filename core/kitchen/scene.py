"""Composes the two kitchens from gymnasium-robotics' Franka Kitchen MJCF plus this project's authored objects."""

from __future__ import annotations

import importlib.util
import os
from functools import lru_cache

import mujoco
import numpy as np

from core.kitchen import layout

ROBOT_ROOT = "panda0_link0"
ARM_JOINTS = tuple(f"robot:panda0_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("robot:panda0_finger_joint1", "robot:panda0_finger_joint2")
EE_SITE = "alan_grip"  # between the finger pads, where a grasp closes (the stock site is 5 cm behind)

BOX = mujoco.mjtGeom.mjGEOM_BOX
CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER
SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE


def stock_kitchen_path() -> str:
    """Path of the installed FrankaKitchen MJCF (the package is used for its assets only)."""
    # find_spec locates the package without importing it (its import registers every robotics env).
    spec = importlib.util.find_spec("gymnasium_robotics")
    assert spec is not None and spec.origin is not None, "gymnasium-robotics is not installed"
    root = os.path.dirname(spec.origin)
    return os.path.join(root, "envs", "assets", "kitchen_franka", "kitchen_assets", "kitchen_env_model.xml")


def _lookat_quat(pos: np.ndarray, lookat: np.ndarray) -> np.ndarray:
    """Quaternion of a MuJoCo camera at ``pos`` looking at ``lookat`` with world z up in the image."""
    forward = lookat - pos
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right)
    up = np.cross(right, forward)
    matrix = np.stack([right, up, -forward], axis=1)  # camera x, y, z (looks along -z) as columns
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, matrix.reshape(-1))
    return quat


def _geom(body: mujoco.MjsBody, name: str, kind: int, size, pos=(0, 0, 0), rgba=(0.8, 0.8, 0.8, 1.0), **extra):
    """A geom that both collides with everything and renders (group 1, like the stock visuals)."""
    geom = body.add_geom(name=name, type=kind, size=list(size) + [0.0] * (3 - len(size)), pos=list(pos))
    geom.rgba = list(rgba)
    geom.group = 1
    geom.contype = 1
    geom.conaffinity = 1
    for key, value in extra.items():
        setattr(geom, key, value)
    return geom


def _add_knife(world: mujoco.MjsBody) -> None:
    pos, quat = layout.KNIFE_POSE
    knife = world.add_body(name="knife", pos=list(pos), quat=list(quat))
    knife.add_freejoint(name="knife")
    # Lies along y, handle towards the robot; thin enough (2.2 cm) to pinch between the fingers.
    _geom(knife, "knife_handle", BOX, (0.011, 0.05, 0.013), (0, -0.04, 0), (0.15, 0.1, 0.08, 1), mass=0.06,
          condim=4, friction=[1.2, 0.01, 0.001])
    _geom(knife, "knife_blade", BOX, (0.014, 0.075, 0.0025), (0, 0.085, -0.0105), (0.85, 0.87, 0.9, 1), mass=0.05,
          condim=4, friction=[0.8, 0.01, 0.001])


def _add_pan(world: mujoco.MjsBody) -> None:
    base = layout.PAN_PEG_BASE
    stand = world.add_body(name="pan_stand", pos=[base[0], base[1] + 0.012, 0.0])
    grey = (0.35, 0.35, 0.38, 1)
    _geom(stand, "pan_stand_post", CYLINDER, (0.012, (base[2] + 0.08 - layout.STOVE_TOP_Z) / 2),
          (0, 0, (base[2] + 0.08 + layout.STOVE_TOP_Z) / 2), grey)
    _geom(stand, "pan_stand_foot", CYLINDER, (0.05, 0.006), (0, 0, layout.STOVE_TOP_Z + 0.006), grey)
    peg = _geom(stand, "pan_peg", CAPSULE, (0.008,), rgba=grey)
    peg.fromto = [0, -0.012, base[2], 0, -0.012 - layout.PAN_PEG_LENGTH, base[2]]
    # A knob at the tip: the pan's loop has to be lifted over it to come off.
    _geom(stand, "pan_peg_tip", SPHERE, (0.012,), (0, -0.012 - layout.PAN_PEG_LENGTH, base[2] + 0.002), grey)

    pos, quat = layout.PAN_HOOK_POSE
    pan = world.add_body(name="pan", pos=list(pos), quat=list(quat))
    pan.add_freejoint(name="pan")
    dark = (0.12, 0.12, 0.13, 1)
    half = layout.PAN_LOOP_HALF + 0.004
    for i, (a, b) in enumerate([((-half, 0, half), (half, 0, half)), ((-half, 0, -half), (half, 0, -half)),
                                ((-half, 0, -half), (-half, 0, half)), ((half, 0, -half), (half, 0, half))]):
        loop = _geom(pan, f"pan_loop{i}", CAPSULE, (0.004,), rgba=(0.6, 0.6, 0.62, 1), mass=0.01)
        loop.fromto = [*a, *b]
    handle = _geom(pan, "pan_handle", CAPSULE, (0.011,), rgba=dark, mass=0.12, condim=4, friction=[1.2, 0.01, 0.001])
    handle.fromto = [0, 0, -half - 0.006, 0, 0, -0.19]
    disc = _geom(pan, "pan_body", CYLINDER, (0.10, 0.012), (0, 0, -0.29), dark, mass=0.5)
    disc.quat = [0.7071068, 0.7071068, 0, 0]


def _add_pot(world: mujoco.MjsBody) -> None:
    pos, quat = layout.POT_POSE
    pot = world.add_body(name="pot", pos=list(pos), quat=list(quat))
    pot.add_freejoint(name="pot")
    steel = (0.62, 0.64, 0.68, 1)
    _geom(pot, "pot_body", CYLINDER, (0.075, 0.055), rgba=steel, mass=0.7)
    _geom(pot, "pot_lid", CYLINDER, (0.07, 0.004), (0, 0, 0.057), (0.3, 0.3, 0.32, 1), mass=0.05)
    _geom(pot, "pot_knob", SPHERE, (0.012,), (0, 0, 0.066), (0.1, 0.1, 0.1, 1), mass=0.01)
    for side in (-1, 1):
        _geom(pot, f"pot_grip{side + 1}", BOX, (0.02, 0.012, 0.006), (side * 0.092, 0, 0.035), (0.1, 0.1, 0.1, 1),
              mass=0.02)


def _add_fridge(world: mujoco.MjsBody) -> None:
    hinge = layout.FRIDGE_HINGE
    white = (0.9, 0.9, 0.88, 1)
    width, depth, height = layout.FRIDGE_SIZE
    back_y = hinge[1] + 0.015 + depth
    carcass = world.add_body(name="fridge", pos=[hinge[0] + width / 2, back_y - depth / 2, hinge[2] + height / 2])
    for name, size, pos in [
        ("back", (width / 2, 0.01, height / 2), (0, depth / 2 - 0.01, 0)),
        ("side0", (0.01, depth / 2, height / 2), (-width / 2 + 0.01, 0, 0)),
        ("side1", (0.01, depth / 2, height / 2), (width / 2 - 0.01, 0, 0)),
        ("top", (width / 2, depth / 2, 0.01), (0, 0, height / 2 - 0.01)),
        ("bottom", (width / 2, depth / 2, 0.01), (0, 0, -height / 2 + 0.01)),
        ("rack", (width / 2 - 0.02, depth / 2 - 0.02, 0.006), (0, 0, 0)),
    ]:
        _geom(carcass, f"fridge_{name}", BOX, size, pos, white if name != "rack" else (0.7, 0.75, 0.8, 1))
    door = world.add_body(name="fridge_door", pos=list(hinge))
    # Hinged on its left edge; positive angles swing the free edge towards the robot (-y).
    door.add_joint(name="fridge_door", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -1], range=[0.0, 1.75],
                   damping=[1.5, 0.0, 0.0], frictionloss=0.3, armature=0.02)
    _geom(door, "fridge_panel", BOX, (width / 2, 0.015, height / 2), (width / 2, 0.0, height / 2),
          (0.82, 0.86, 0.9, 1), mass=2.0)
    metal = (0.55, 0.55, 0.58, 1)
    handle_x = width - 0.06
    bar = _geom(door, "fridge_handle", CAPSULE, (0.017,), rgba=metal, mass=0.05)
    _slippery_about_axis(bar)
    # The bar stands 8 cm off the door so an open gripper fits around it.
    bar.fromto = [handle_x, -0.10, 0.24, handle_x, -0.10, 0.46]
    for i, z in enumerate((0.25, 0.45)):
        post = _geom(door, f"fridge_post{i}", CAPSULE, (0.008,), rgba=metal, mass=0.01)
        post.fromto = [handle_x, -0.015, z, handle_x, -0.10, z]


def _add_authored_objects(spec: mujoco.MjSpec, kitchen: str) -> None:
    """Add this project's objects, with inertia computed from their own geoms.

    The stock model computes inertia from geom groups 3-5 only (its collision geoms); ours are
    single collide-and-render geoms in group 1, so their inertia comes from a separate compile.
    """
    builders = (_add_knife, _add_pan) if kitchen == "kitchen1" else (_add_pot, _add_fridge)
    scratch = mujoco.MjSpec()
    for build in builders:
        build(scratch.worldbody)
        build(spec.worldbody)
    model = scratch.compile()
    for body in spec.worldbody.bodies:
        index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body.name)
        if index < 0 or model.body_mass[index] <= 0:
            continue
        body.explicitinertial = True
        body.mass = float(model.body_mass[index])
        body.ipos = list(model.body_ipos[index])
        body.iquat = list(model.body_iquat[index])
        body.inertia = list(model.body_inertia[index])


def _slippery_about_axis(geom: mujoco.MjsGeom) -> None:
    """A round handle turns in a pinch grasp: sliding friction only (no torsional), which wins over the
    fingers' own contact settings through the higher priority."""
    geom.priority = 1
    geom.condim = 3
    geom.friction = [1.0, 0.0, 0.0]
    geom.solref = [0.005, 1.0]  # stiff, so the closing fingers do not sink into it
    geom.solimp = [0.95, 0.99, 0.001, 0.5, 2.0]


def _name_handles(spec: mujoco.MjSpec) -> None:
    """Name the stock cabinets' handle geoms so masks and priors can find them."""
    for body_name, label in (("hingerightdoor", "cabinet_handle"), ("slidelink", "shelf_handle")):
        body = spec.body(body_name)
        if body is None:
            continue
        visual = [geom for geom in body.geoms if geom.type == CYLINDER and geom.group != 4 and not geom.name]
        bar = max(visual, key=lambda geom: geom.size[1])  # the grip; the shorter cylinders are its posts
        bar.name = label
        for index, post in enumerate(geom for geom in visual if geom is not bar):
            post.name = f"{label}_post{index}"
        for geom in body.geoms:
            if geom.type == CYLINDER and geom.group == 4:
                _slippery_about_axis(geom)


POLICY_GEOM_GROUPS = (0, 1, 1, 1, 0, 0)
"""Geom groups the policy camera draws: the robot's coarse collision meshes (group 3, 2.3k triangles)
instead of its visual meshes (group 0, 134k triangles, which made up most of a frame's cost)."""


def _prepare_policy_geoms(spec: mujoco.MjSpec) -> None:
    """Paint the arm's collision geoms like its visual ones and move the other group-0 geoms (floor,
    pedestal) to group 2, so that group 0 is exactly the arm's detailed look (for people's renders)."""
    robot = {body.name for body in spec.body(ROBOT_ROOT).find_all(mujoco.mjtObj.mjOBJ_BODY)} | {ROBOT_ROOT}
    for geom in spec.geoms:
        owner = geom.parent.name
        if geom.group == 3:
            assert owner in robot, f"group 3 is the arm's collision geoms, found {geom.name!r} on {owner!r}"
            geom.rgba = [0.95, 0.99, 0.92, 1.0]
        elif geom.group == 0 and owner not in robot:
            geom.group = 2


@lru_cache(maxsize=4)
def build_model(kitchen: str) -> mujoco.MjModel:
    """Compile the MuJoCo model of ``kitchen`` (cached; every environment gets its own MjData)."""
    assert kitchen in layout.KITCHENS, f"unknown kitchen {kitchen!r}; expected one of {sorted(layout.KITCHENS)}"
    spec = mujoco.MjSpec.from_file(stock_kitchen_path())
    spec.delete(spec.body("kettle"))
    spec.delete(spec.body("hoodroot"))
    spec.delete(spec.keys[0])
    if kitchen == "kitchen1":
        spec.delete(spec.body("slidecabinet"))
        spec.body("hingecabinet").pos = list(layout.CABINET_POS)
    else:
        spec.delete(spec.body("hingecabinet"))
        spec.delete(spec.body("microwave"))
        spec.body("slidecabinet").pos = list(layout.SHELF_POS)
    _name_handles(spec)

    # The arm: gravity compensated (as the real Panda's controller is), snappier joints than the stock damping.
    spec.body("panda0_link7").add_site(name=EE_SITE, pos=[0, 0, 0.245], euler=[0, 0, -0.785398], size=[0.005] * 3,
                                       group=3)
    for body in spec.body(ROBOT_ROOT).find_all(mujoco.mjtObj.mjOBJ_BODY):
        body.gravcomp = 1.0
    for name in ARM_JOINTS:
        spec.joint(name).damping = [50.0 if name[-1] in "1234" else 8.0, 0.0, 0.0]
    for name in FINGER_JOINTS:
        spec.joint(name).damping = [5.0, 0.0, 0.0]
        spec.joint(name).armature = 0.05
    for actuator in spec.actuators:
        if "gripper" in actuator.name:  # a firmer grip than the stock 500 N/m: holds the 0.7 kg pan
            actuator.gainprm[0] = 1500.0
            actuator.biasprm[1] = -1500.0

    _add_authored_objects(spec, kitchen)

    for camera in layout.CAMERAS[kitchen]:
        pos = np.array(camera.pos)
        spec.worldbody.add_camera(name=camera.name, pos=list(pos), quat=list(_lookat_quat(pos, np.array(camera.lookat))),
                         fovy=camera.fovy)
    _prepare_policy_geoms(spec)
    # Offscreen buffers and shadow maps are allocated per renderer: keep them no larger than needed.
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    spec.visual.quality.shadowsize = 2048
    spec.option.timestep = 0.002
    spec.option.noslip_iterations = 0
    return spec.compile()
