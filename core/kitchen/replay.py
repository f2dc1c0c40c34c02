"""Rebuilding a stored step of a trajectory in the kitchen (arm joints and object states) and rendering it
for people: any camera, any size, without touching a live simulation."""

from __future__ import annotations

import mujoco
import numpy as np

from core.kitchen.env import AlanKitchenEnv
from core.kitchen.layout import KITCHENS
from core.kitchen.objects import SceneObjects
from core.kitchen.scene import ARM_JOINTS, FINGER_JOINTS


def pose_from_record(model: mujoco.MjModel, objects: SceneObjects, data: mujoco.MjData, proprio: np.ndarray,
                     object_state: np.ndarray) -> None:
    """Set ``data.qpos`` from one stored step: arm joints and gripper from proprioception, objects from their state.

    Proprioception ends with the 7 arm joint angles and holds the gripper width at index 7 (after the
    end-effector position and quaternion); each finger opens by half the width.
    """
    arm = [model.joint(name).qposadr[0] for name in ARM_JOINTS]
    fingers = [model.joint(name).qposadr[0] for name in FINGER_JOINTS]
    assert proprio.ndim == 1 and proprio.shape[0] >= 8 + len(arm), proprio.shape
    data.qpos[arm] = proprio[-len(arm):]
    data.qpos[fingers] = proprio[7] / 2.0
    for label, values in objects.split(np.asarray(object_state, dtype=np.float64)).items():
        data.qpos[objects.qpos_slices[objects.labels.index(label)]] = values


class RecordRenderer:
    """Renders stored steps of one kitchen: its own model, MjData and renderers (an EGL context belongs to
    the thread that made it, so call it from one thread)."""

    def __init__(self, kitchen: str) -> None:
        self.env = AlanKitchenEnv(kitchen=kitchen, target=KITCHENS[kitchen][0])
        self.env.reset(seed=0)
        self.data = mujoco.MjData(self.env.model)
        self.data.qpos[:] = self.env.data.qpos

    @property
    def cameras(self) -> tuple[str, ...]:
        return self.env.cameras

    @property
    def policy_camera(self) -> str:
        """The camera farther from the arm's home pose, whose wider view the policy sees."""
        return self.env.policy_camera

    def misfit(self, proprio_size: int, object_state_size: int) -> str | None:
        """Why records of these sizes cannot pose this kitchen (None when they can)."""
        needed = 8 + len(ARM_JOINTS)
        if proprio_size < needed or object_state_size != self.env.objects.state_size:
            return (f"its record (proprioception of {proprio_size} values, object state of {object_state_size}) does not "
                    f"fit {self.env.kitchen}'s scene (at least {needed} and exactly {self.env.objects.state_size})")
        return None

    def render(self, proprio: np.ndarray, object_state: np.ndarray, camera: str, size: int) -> np.ndarray:
        """(size, size, 3) uint8: the step posed from its record, seen from ``camera``."""
        assert camera in self.env.cameras, f"camera must be one of {self.env.cameras}, got {camera!r}"
        pose_from_record(self.env.model, self.env.objects, self.data, proprio, object_state)
        # Cameras and lights are placed by mj_camlight, which kinematics alone does not run.
        mujoco.mj_kinematics(self.env.model, self.data)
        mujoco.mj_camlight(self.env.model, self.data)
        return self.env.renderer.render(self.data, camera, size, size)["rgb"]

    def close(self) -> None:
        self.env.close()
