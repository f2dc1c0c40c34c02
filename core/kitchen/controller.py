"""Differential inverse kinematics for the Panda: end-effector pose targets -> joint position targets."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from core.kitchen import layout, scene

ORIENTATIONS: dict[str, np.ndarray] = {
    # Columns are the end-effector site's x, y (finger opening) and z (approach) axes in the world.
    "down": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]).T,
    "forward": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).T,
}
"""Named gripper orientations the resets use: pointing down or forward (+y), fingers opening along x."""


def equivalent_rotations(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The two rotations that realise a named orientation: the parallel gripper looks the same turned
    half a turn about its approach axis, and the arm often reaches one far more comfortably."""
    rotation = ORIENTATIONS[name]
    return rotation, rotation @ np.diag([-1.0, -1.0, 1.0])


def nearest_rotation(name: str, current: np.ndarray) -> np.ndarray:
    """Of a named orientation's two rotations, the one closest to ``current``."""
    return min(equivalent_rotations(name), key=lambda rotation: np.linalg.norm(rotation_error(rotation, current)))


@dataclass(frozen=True)
class ControllerConfig:
    """Action scaling and the damped-least-squares solver's settings."""

    max_translation: float = 0.05  # metres per step at |action| = 1
    max_rotation: float = 0.25  # radians per step at |action| = 1
    damping: float = 0.02
    iterations: int = 8
    reset_iterations: int = 200
    posture_gain: float = 0.05  # pull towards a posture in the Jacobian's null space
    substeps: int = 50  # physics steps of 2 ms per action
    # The gripper command a_6 closes above +deadband, opens below -deadband and holds in between
    # (docs/science.md, "Gripper semantics"); 0 is the plain sign rule (a_6 > 0 closes, else opens).
    gripper_deadband: float = 0.0

    def __post_init__(self) -> None:
        assert 0.0 <= self.gripper_deadband < 1.0, self.gripper_deadband


def gripper_closed(command: float, closed: bool, deadband: float) -> bool:
    """Whether the fingers are commanded shut after gripper command ``command`` when they were ``closed``."""
    if deadband == 0.0:
        return command > 0.0
    if command > deadband:
        return True
    if command < -deadband:
        return False
    return closed


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, np.asarray(quat, dtype=np.float64))
    return matrix.reshape(3, 3)


def mat_to_quat(matrix: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(matrix, dtype=np.float64).reshape(-1))
    return quat


def axis_angle_to_mat(rotvec: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-9:
        return np.eye(3)
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, rotvec / angle, angle)
    return quat_to_mat(quat)


def rotation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Axis-angle (world frame) that rotates ``current`` onto ``target``."""
    error_quat = np.zeros(3)
    quat_target, quat_current = mat_to_quat(target), mat_to_quat(current)
    difference = np.zeros(4)
    conjugate = np.zeros(4)
    mujoco.mju_negQuat(conjugate, quat_current)
    mujoco.mju_mulQuat(difference, quat_target, conjugate)
    mujoco.mju_quat2Vel(error_quat, difference, 1.0)
    return error_quat


class DifferentialIK:
    """Damped least squares on the 7 arm joints, run on a scratch MjData so the simulation is untouched."""

    def __init__(self, model: mujoco.MjModel, config: ControllerConfig = ControllerConfig()):
        self.model = model
        self.config = config
        self.posture = layout.HOME_QPOS.copy()  # the null-space pull; the env sets it to each episode's start
        self.scratch = mujoco.MjData(model)
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, scene.EE_SITE)
        joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in scene.ARM_JOINTS]
        self.qpos_index = np.array([model.jnt_qposadr[j] for j in joints])
        self.dof_index = np.array([model.jnt_dofadr[j] for j in joints])
        ranges = model.jnt_range[joints]
        margin = 0.02
        self.lower, self.upper = ranges[:, 0] + margin, ranges[:, 1] - margin
        self.jacobian_position = np.zeros((3, model.nv))
        self.jacobian_rotation = np.zeros((3, model.nv))

    def site_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return data.site_xpos[self.site].copy(), data.site_xmat[self.site].reshape(3, 3).copy()

    def solve(self, qpos: np.ndarray, target_pos: np.ndarray, target_rot: np.ndarray,
              iterations: int | None = None) -> np.ndarray:
        """Arm joint angles (7,) that bring the end-effector site towards the target pose, within joint limits."""
        assert qpos.shape == (self.model.nq,), (qpos.shape, self.model.nq)
        data = self.scratch
        data.qpos[:] = qpos
        arm = data.qpos[self.qpos_index].copy()
        eye = np.eye(6)
        for _ in range(iterations or self.config.iterations):
            data.qpos[self.qpos_index] = arm
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_comPos(self.model, data)
            position, rotation = self.site_pose(data)
            error = np.concatenate([target_pos - position, rotation_error(target_rot, rotation)])
            mujoco.mj_jacSite(self.model, data, self.jacobian_position, self.jacobian_rotation, self.site)
            jacobian = np.concatenate([self.jacobian_position, self.jacobian_rotation])[:, self.dof_index]
            damped = jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + self.config.damping**2 * eye)
            step = damped @ error
            null_space = np.eye(7) - damped @ jacobian
            step += null_space @ (self.config.posture_gain * (self.posture - arm))
            arm = np.clip(arm + step, self.lower, self.upper)
        return arm

    def forward(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector site pose for joint configuration ``qpos`` (full model qpos)."""
        self.scratch.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.scratch)
        return self.site_pose(self.scratch)

    def target_from_action(self, data: mujoco.MjData, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pose an action asks for: current pose moved by the scaled deltas, clipped to the workspace."""
        position, rotation = self.site_pose(data)
        target_pos = np.clip(position + self.config.max_translation * action[:3],
                             layout.WORKSPACE_LOW, layout.WORKSPACE_HIGH)
        target_rot = axis_angle_to_mat(self.config.max_rotation * action[3:6]) @ rotation
        return target_pos, target_rot
