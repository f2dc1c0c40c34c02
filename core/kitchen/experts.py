"""Privileged scripted experts, one per setting: they prove each task is feasible with this action space."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.kitchen import layout
from core.kitchen.controller import axis_angle_to_mat, nearest_rotation, rotation_error
from core.kitchen.env import AlanKitchenEnv

Policy = Callable[[np.ndarray, dict], np.ndarray]


@dataclass(frozen=True)
class Waypoint:
    """Go to ``offset`` from the target part (world frame) with the gripper closed or open; ``hold``
    steps are spent there before moving on (e.g. while the fingers close)."""

    offset: tuple[float, float, float]
    close: bool
    tolerance: float = 0.015
    hold: int = 0


def _toward(env: AlanKitchenEnv, position: np.ndarray, rotation: np.ndarray, close: bool) -> np.ndarray:
    """The action that moves the end effector toward a pose (saturating at the action limits)."""
    current, current_rotation = env.ik.site_pose(env.data)
    config = env.controller_config
    translation = np.clip((position - current) / config.max_translation, -1.0, 1.0)
    turn = np.clip(rotation_error(rotation, current_rotation) / config.max_rotation, -1.0, 1.0)
    return np.concatenate([translation, turn, [1.0 if close else -1.0]]).astype(np.float32)


class WaypointExpert:
    """Visits waypoints relative to the target's part, captured when the episode starts."""

    def __init__(self, env: AlanKitchenEnv, waypoints: tuple[Waypoint, ...], yaw: float = 0.0):
        self.env = env
        self.waypoints = waypoints
        self.index = 0
        self.held = 0
        self.anchor = env.part_position(env.target)
        rotation = nearest_rotation(layout.OBJECTS[env.target].reset_orientation, env.ik.site_pose(env.data)[1])
        self.rotation = axis_angle_to_mat(np.array([0.0, 0.0, yaw])) @ rotation

    def __call__(self, observation: np.ndarray, info: dict) -> np.ndarray:
        last = len(self.waypoints) - 1
        waypoint = self.waypoints[self.index]
        goal = self.anchor + np.array(waypoint.offset)
        if self.index < last and np.linalg.norm(self.env.ee_position() - goal) < waypoint.tolerance:
            self.held += 1
            if self.held > waypoint.hold:
                self.index, self.held = self.index + 1, 0
                waypoint = self.waypoints[self.index]
                goal = self.anchor + np.array(waypoint.offset)
        return _toward(self.env, goal, self.rotation, waypoint.close)


class DoorExpert:
    """Grasps a hinged door's handle, then walks it around the hinge, turning the gripper with the door.

    Each step aims one arc length (``arc_length``, below the 5 cm action limit) further round. The
    gripper turns by ``turn`` times the door's angle (the round handle also turns in the grasp), which
    keeps the wrist away from its joint limits."""

    def __init__(self, env: AlanKitchenEnv, arc_length: float = 0.045, close_steps: int = 2, turn: float = 0.5):
        self.env = env
        item = layout.OBJECTS[env.target]
        self.joint = env.model.joint(item.joint)
        self.hinge = env.data.xpos[env.model.body(item.body).id].copy()
        self.axis = env.data.xaxis[self.joint.id].copy()  # world frame; positive angles turn about it
        self.low, self.high = self.joint.range
        self.start_angle = float(env.data.qpos[self.joint.qposadr[0]])
        # Open it unless it is already mostly open, then close it.
        self.direction = 1.0 if self.start_angle < 0.5 * (self.low + self.high) else -1.0
        self.rotation = nearest_rotation(item.reset_orientation, env.ik.site_pose(env.data)[1])
        radius = np.linalg.norm((env.part_position(env.target) - self.hinge)[:2])
        self.arc_step, self.close_steps, self.turn = float(arc_length / radius), close_steps, turn
        self.grasped = 0

    def __call__(self, observation: np.ndarray, info: dict) -> np.ndarray:
        env = self.env
        handle = env.part_position(env.target)
        angle = float(env.data.qpos[self.joint.qposadr[0]])
        rotation = self._turn(self.turn * (angle - self.start_angle)) @ self.rotation
        if self.grasped < self.close_steps:
            if np.linalg.norm(env.ee_position() - handle) < 0.015 or self.grasped > 0:
                self.grasped += 1
                return _toward(env, handle, rotation, close=True)
            return _toward(env, handle, rotation, close=False)
        goal = self.hinge + self._turn(self.direction * self.arc_step) @ (handle - self.hinge)
        turned = self._turn(self.turn * (angle + self.direction * self.arc_step - self.start_angle)) @ self.rotation
        return _toward(env, goal, turned, close=True)

    def _turn(self, angle: float) -> np.ndarray:
        return axis_angle_to_mat(self.axis * angle)


def _knife_yaw(env: AlanKitchenEnv) -> float:
    """How far the knife lies turned about the vertical from its authored pose, folded into
    [-pi/2, pi/2] (the parallel gripper is symmetric), so the fingers close across its handle."""
    rotation = env.data.xmat[env.model.body("knife").id].reshape(3, 3)
    yaw = float(np.arctan2(rotation[1, 1], rotation[0, 1]) - np.pi / 2)  # its long (y) axis
    return float((yaw + np.pi / 2) % np.pi - np.pi / 2)


def expert_policy(env: AlanKitchenEnv) -> Policy:
    """A scripted policy for ``env.target`` from the state right after ``env.reset`` (call it then).

    Doors are opened, or closed when they start mostly open; the shelf panel is pushed towards its
    far end; the knife is grasped across its handle however it lies."""
    target = env.target
    if target in ("cabinet", "fridge"):
        return DoorExpert(env)
    shelf = env.model.joint("slide_cabinet") if target == "shelf" else None
    push = 1.0
    if shelf is not None and env.data.qpos[shelf.qposadr[0]] > shelf.range.mean():
        push = -1.0  # mostly open: push it shut from the other side of the handle
    plans: dict[str, tuple[Waypoint, ...]] = {
        "knife": (Waypoint((0, 0, 0.03), False), Waypoint((0, 0, 0.004), False, 0.008),
                  Waypoint((0, 0, 0.004), True, 0.03, hold=1), Waypoint((0, 0, 0.15), True)),
        "pan": (Waypoint((0, -0.03, 0), False, 0.02), Waypoint((0, 0, 0), False, 0.01),
                Waypoint((0, 0, 0), True, 0.03, hold=1), Waypoint((0, 0, 0.03), True, 0.008),
                Waypoint((0, -0.16, 0.03), True)),
        "shelf": (Waypoint((-0.07 * push, -0.07, 0), True, 0.03), Waypoint((-0.07 * push, 0, 0), True, 0.02),
                  Waypoint((0.16 * push, 0, 0), True)),
        "pot": (Waypoint((0, -0.14, -0.06), True, 0.02), Waypoint((0, 0.06, -0.06), True)),
    }
    return WaypointExpert(env, plans[target], yaw=_knife_yaw(env) if target == "knife" else 0.0)
