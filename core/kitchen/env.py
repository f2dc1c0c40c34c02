"""AlanKitchenEnv: the Gymnasium environment over the two simulated play kitchens."""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from core.kitchen import layout, oracle, priors, scene
from core.kitchen.camera import CameraFrame
from core.kitchen.controller import (
    ControllerConfig,
    DifferentialIK,
    axis_angle_to_mat,
    equivalent_rotations,
    gripper_closed,
    rotation_error,
)
from core.kitchen.objects import SceneObjects
from core.kitchen.render import CameraIntrinsics, KitchenRenderer

RESET_MODES = ("prior", "workspace", "all_objects")
WORKSPACE_RESET_LOW = np.array([-0.4, 0.2, 1.8])
WORKSPACE_RESET_HIGH = np.array([0.35, 0.6, 2.25])
GRIPPER_OPEN = 0.04
CONTROL_HZ = 10  # one action per 0.1 s of simulated time (50 physics substeps)
ACTION_NAMES = ("dx", "dy", "dz", "rx", "ry", "rz", "gripper")
"""The action's components: end-effector translation, axis-angle rotation, gripper (> 0 closes), each in [-1, 1]."""
PROPRIO_NAMES = ("ee_x", "ee_y", "ee_z", "ee_qw", "ee_qx", "ee_qy", "ee_qz", "gripper_width",
                 *(f"joint_{joint}" for joint in range(1, 8)))
"""``AlanKitchenEnv.proprio``'s components, in order."""
STANDOFF_SCALES = (1.0, 1.5, 2.0, 3.0)  # prior resets back off along the stand-off while the arm would push an object
PLACEMENT_TOLERANCE = 0.005  # how much (m or rad) placing the arm may move an object's state
REACH_TOLERANCE = 0.08
"""How far (m) a prior reset may leave the end effector from the start it aimed at before the part counts as
out of the arm's reach (the inverse kinematics fell short: the arm cannot get there). Then the target object
is put back where the scene started it, the paper's human reset of an un-resettable state, counted in
``info["interventions"]``. The cabinet's misses stayed under 6 cm over 450 resets; the knife's, once random
play had pushed it against the back wall, were 10 cm and more (docs/science.md §21)."""


class AlanKitchenEnv(gym.Env):
    """A Franka Panda in one of two play kitchens, three objects each (see ``layout.KITCHENS``).

    Observation: the policy camera's RGB (H, W, 3) uint8. Action (7,) in [-1, 1]: end-effector
    translation (up to 5 cm), rotation as axis-angle (up to 0.25 rad), gripper (> 0 closes), run by
    differential IK over 50 physics substeps (0.1 s). Rewards are 0 (exploration is reward-free);
    episodes truncate after ``episode_length`` steps. Between episodes only the arm is reset, to the
    visual prior of ``target`` ("prior": detected again whenever an object moved, the end effector a
    few centimetres from the part) or anywhere in the workspace ("workspace"); objects stay as
    left, unless unrecoverable (counted in ``info["interventions"]``). "all_objects" also restores every
    object each episode. ``reset(seed=...)`` starts a fresh kitchen.

    The policy camera is the one farther from the end effector's home pose; its frames skip shadows,
    reflections and multisampling and draw the arm's coarse collision meshes (``pretty=True`` renders
    are for people). ``info``: proprio (15,), object_state (K,), the oracle's events for ``target``
    judged against the episode's start (latched at the first success, with its step), interventions,
    reset_target and t. ``advance(action)`` is ``step`` without the render.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(self, kitchen: str = "kitchen1", target: str = "cabinet", image_size: int = 128,
                 episode_length: int = 20, reset_mode: str = "prior", render_mode: str | None = None,
                 controller: ControllerConfig = ControllerConfig(), prior: priors.PriorConfig = priors.PriorConfig()):
        assert kitchen in layout.KITCHENS, f"kitchen must be one of {sorted(layout.KITCHENS)}, got {kitchen!r}"
        assert target in layout.KITCHENS[kitchen], f"{kitchen} targets are {layout.KITCHENS[kitchen]}, got {target!r}"
        assert reset_mode in RESET_MODES, f"reset_mode must be one of {RESET_MODES}, got {reset_mode!r}"
        assert render_mode in (None, "rgb_array"), render_mode
        self.kitchen, self.target = kitchen, target
        self.image_size, self.episode_length = int(image_size), int(episode_length)
        self.reset_mode, self.render_mode = reset_mode, render_mode
        self.controller_config, self.prior_config = controller, prior

        self.model = copy.deepcopy(scene.build_model(kitchen))
        self.data = mujoco.MjData(self.model)
        self.objects = SceneObjects(self.model, kitchen)
        self.detector: priors.ObjectDetector = priors.SimObjectDetector(self.objects)
        self.ik = DifferentialIK(self.model, controller)
        self.renderer = KitchenRenderer(self.model)
        self.cameras = tuple(camera.name for camera in layout.CAMERAS[kitchen])
        self._arm_qpos = self.ik.qpos_index
        fingers = [self.model.joint(name).qposadr[0] for name in scene.FINGER_JOINTS]
        self._finger_qpos = np.array(fingers)

        self.observation_space = gym.spaces.Box(0, 255, (self.image_size, self.image_size, 3), np.uint8)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (7,), np.float32)

        self._initial_qpos = self._settle_initial_scene()
        home_ee, _ = self.ik.forward(self._initial_qpos)
        distances = [np.linalg.norm(np.array(camera.pos) - home_ee) for camera in layout.CAMERAS[kitchen]]
        self.policy_camera = self.cameras[int(np.argmax(distances))]
        self.prior_target: priors.PriorTarget | None = None
        self._prior_arm: np.ndarray | None = None  # reset joints for the un-jittered prior target
        self._detected: priors.PriorTarget | None = None  # the latest detection (its layout stand-off)
        self._located_state: np.ndarray | None = None  # the objects' state when the prior was last detected
        self._standoff_scale: float | None = None  # how far the stand-off had to grow for the last reset
        self.interventions = 0
        self.divergences = 0  # physics blow-ups caught and repaired (should stay 0)
        self._fresh = True
        self._t = 0
        self._start_state = self.objects.object_state(self.data)
        self._events: dict[str, Any] = {"success": False, "event": None}
        self._reset_target = np.zeros(3)
        self._gripper_closed = False

    # ----------------------------------------------------------------------------------- set-up
    def _settle_initial_scene(self) -> np.ndarray:
        """The kitchen's initial state: arm at home, gripper open, objects settled under gravity."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._arm_qpos] = layout.HOME_QPOS
        self.data.qpos[self._finger_qpos] = GRIPPER_OPEN
        self._hold_arm()
        mujoco.mj_step(self.model, self.data, nstep=400)
        self.data.qvel[:] = 0.0
        return self.data.qpos.copy()

    def _restore_initial_scene(self) -> None:
        """Every object and the arm back to the initial state, solver warm start and clock included."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self._initial_qpos
        self._hold_arm()
        mujoco.mj_forward(self.model, self.data)

    def _hold_arm(self) -> None:
        self.data.ctrl[:7] = self.data.qpos[self._arm_qpos]
        self.data.ctrl[7:9] = self.data.qpos[self._finger_qpos]

    def _place_arm(self, arm_qpos: np.ndarray, gripper: float = GRIPPER_OPEN) -> None:
        """Teleport the arm (the objects stay) and let the scene settle for a few substeps."""
        self.data.qpos[self._arm_qpos] = arm_qpos
        self.data.qpos[self._finger_qpos] = gripper
        self.data.qvel[:] = 0.0
        self._hold_arm()
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_step(self.model, self.data, nstep=25)
        mujoco.mj_forward(self.model, self.data)

    def solve_reset(self, position: np.ndarray, orientation: str) -> np.ndarray:
        """Arm joints that put the end effector at ``position`` with a named orientation, found by
        following a straight path from the home pose (so the same target always gives the same pose);
        of the orientation's two equivalent rotations, the one reached more exactly wins."""
        self.ik.posture = layout.HOME_QPOS.copy()
        best, best_error = None, np.inf
        for target_rot in equivalent_rotations(orientation):
            qpos = self._initial_qpos.copy()
            start_pos, start_rot = self.ik.forward(qpos)
            rotation = rotation_error(target_rot, start_rot)
            segments = 30
            for i in range(1, segments + 1):
                fraction = i / segments
                waypoint = start_pos + (position - start_pos) * fraction
                turned = axis_angle_to_mat(rotation * fraction) @ start_rot
                qpos[self._arm_qpos] = self.ik.solve(qpos, waypoint, turned, 6)
            qpos[self._arm_qpos] = self.ik.solve(qpos, position, target_rot, 60)
            reached_pos, reached_rot = self.ik.forward(qpos)
            error = np.linalg.norm(reached_pos - position) + 0.1 * np.linalg.norm(rotation_error(target_rot, reached_rot))
            if error < best_error - 1e-6:
                best, best_error = qpos[self._arm_qpos].copy(), error
        return best

    def _moved_since_located(self, tolerance: float = 0.005) -> bool:
        """True when any object moved since the prior was last detected (an opened door's handle, a pushed
        pot): the detector then runs again, as the robot's would on each episode's first frame. Unmoved
        objects give the same masks, so the detection is reused."""
        now = self.objects.object_state(self.data)
        return bool(np.max(np.abs(now - self._located_state)) > tolerance)

    def _out_of_reach(self) -> bool:
        """True when the prior reset left the end effector more than ``REACH_TOLERANCE`` from its start."""
        return bool(np.linalg.norm(self.ee_position() - self._reset_target) > REACH_TOLERANCE)

    def _target_moved(self) -> bool:
        """True when the target object is not where the scene started it."""
        index = self.objects.labels.index(self.target)
        span = self.objects.qpos_slices[index]
        return bool(np.max(np.abs(self.data.qpos[span] - self._initial_qpos[span])) > PLACEMENT_TOLERANCE)

    def _forget_prior(self) -> None:
        self.prior_target = self._prior_arm = self._detected = self._located_state = self._standoff_scale = None

    def _detect_prior(self) -> None:
        """Run the detector with the arm posed at home, out of the view. The pose is kinematic only (no
        physics step), so nothing in the scene is pushed; the arm goes back where it was. When the part
        is hidden from both cameras, the last detection stands."""
        arm = self.data.qpos[self._arm_qpos].copy()
        self.data.qpos[self._arm_qpos] = layout.HOME_QPOS
        mujoco.mj_forward(self.model, self.data)
        detected = priors.locate(self.prior_frames(), self.target, self.detector, required=self._detected is None)
        self.data.qpos[self._arm_qpos] = arm
        mujoco.mj_forward(self.model, self.data)
        self._located_state = self.objects.object_state(self.data)
        if detected is not None:
            self._detected, self._standoff_scale = detected, None

    def _prior_start(self, orientation: str) -> tuple[np.ndarray, np.ndarray]:
        """(reset target, arm joints) near the detected part: the layout's stand-off, lengthened (see
        ``STANDOFF_SCALES``) while placing the arm there would push an object (a door opened towards the
        robot leaves less room in front of its handle); the objects are put back after each such try."""
        qpos = self.data.qpos.copy()
        before = self.objects.object_state(self.data)
        scales = STANDOFF_SCALES[STANDOFF_SCALES.index(self._standoff_scale or 1.0):]
        for scale in scales:
            if scale != self._standoff_scale:
                self.prior_target = dataclasses.replace(self._detected, standoff=self._detected.standoff * scale)
                nominal = np.clip(self.prior_target.centre + self.prior_target.standoff,
                                  layout.WORKSPACE_LOW, layout.WORKSPACE_HIGH)
                self._prior_arm = self.solve_reset(nominal, orientation)
                self._standoff_scale = scale
            target = self.prior_target.reset_target(self.np_random, self.prior_config.jitter)
            target = np.clip(target, layout.WORKSPACE_LOW, layout.WORKSPACE_HIGH)
            arm = self._refine(self._prior_arm, target)  # a small step from the nominal pose
            self._place_arm(arm)
            if np.max(np.abs(self.objects.object_state(self.data) - before)) <= PLACEMENT_TOLERANCE:
                break
            if scale != scales[-1]:
                self.data.qpos[:], self.data.qvel[:] = qpos, 0.0
                mujoco.mj_forward(self.model, self.data)
        return target, arm

    def _sample_workspace_start(self, attempts: int = 10) -> tuple[np.ndarray, np.ndarray]:
        """A uniformly drawn gripper-down start the arm actually reaches: redrawn when IK falls short
        or the arm, once placed, is pushed away by furniture it would pass through."""
        for _ in range(attempts):
            target = self.np_random.uniform(WORKSPACE_RESET_LOW, WORKSPACE_RESET_HIGH)
            arm = self.solve_reset(target, "down")
            self._place_arm(arm)
            if np.linalg.norm(self.ee_position() - target) < 0.02:
                break
        return target, arm

    def _refine(self, arm: np.ndarray, position: np.ndarray) -> np.ndarray:
        """IK from ``arm`` to ``position``, keeping that configuration's gripper orientation."""
        qpos = self._initial_qpos.copy()
        qpos[self._arm_qpos] = arm
        _, rotation = self.ik.forward(qpos)
        self.ik.posture = arm
        return self.ik.solve(qpos, position, rotation, 30)

    # ----------------------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None or self._fresh or self.reset_mode == "all_objects":
            self._restore_initial_scene()
            if seed is not None or self._fresh:
                # A seeded reset starts as a new kitchen would: what earlier episodes learnt about where the
                # prior's part is and how far its stand-off had to grow is forgotten with them, so one
                # environment reused across runs (the in-process grid) gives each run the start it would
                # have had alone.
                self._forget_prior()
                self.interventions = self.divergences = 0
            self._fresh = False
        else:
            for label in self.objects.labels:
                if self.objects.needs_intervention(self.data, label):
                    self.objects.restore(self.data, label, self._initial_qpos)
                    self.interventions += 1
        orientation = layout.OBJECTS[self.target].reset_orientation
        if self.reset_mode == "workspace":
            self._reset_target, arm = self._sample_workspace_start()
        else:
            if self.prior_target is None or self._moved_since_located():
                self._detect_prior()
            self._reset_target, arm = self._prior_start(orientation)
            if self._out_of_reach() and self._target_moved():
                # The arm cannot get to the part where play left it (a knife pushed against the back wall):
                # put the object back, as the paper's human does, and start again from the fresh detection.
                self.objects.restore(self.data, self.target, self._initial_qpos)
                mujoco.mj_forward(self.model, self.data)
                self.interventions += 1
                self._detect_prior()
                self._reset_target, arm = self._prior_start(orientation)
        self.ik.posture = arm
        self._gripper_closed = False
        self._t = 0
        self._start_state = self.objects.object_state(self.data)
        self._events = {"success": False, "event": None}
        return self._observation(), self._info()

    def step(self, action):
        info = self.advance(action)
        truncated = self._t >= self.episode_length
        return self._observation(), 0.0, False, truncated, info

    def advance(self, action) -> dict[str, Any]:
        """``step`` without the camera render: controller, physics, oracle; returns the step's info."""
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(7), -1.0, 1.0)
        target_pos, target_rot = self.ik.target_from_action(self.data, action)
        self.data.ctrl[:7] = self.ik.solve(self.data.qpos, target_pos, target_rot)
        self._gripper_closed = gripper_closed(float(action[6]), self._gripper_closed,
                                              self.controller_config.gripper_deadband)
        self.data.ctrl[7:9] = 0.0 if self._gripper_closed else GRIPPER_OPEN
        mujoco.mj_step(self.model, self.data, nstep=self.controller_config.substeps)
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            # The solver diverged: put the whole kitchen back and count it as an intervention.
            self._restore_initial_scene()
            self.interventions += 1
            self.divergences += 1
        # mj_step leaves positions-derived quantities one substep stale; recompute them for the readings.
        mujoco.mj_forward(self.model, self.data)
        self._t += 1
        if not self._events["success"]:
            verdict = oracle.judge(self.target, self._start_state, self.objects.object_state(self.data))
            if verdict["success"]:
                self._events = {**verdict, "step": self._t}
        return self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.render_camera(self.policy_camera, size=max(self.image_size, 256), pretty=True)["rgb"]

    def close(self):
        self.renderer.close()

    # ----------------------------------------------------------------------------------- readings
    def _observation(self) -> np.ndarray:
        return self.render_camera(self.policy_camera)["rgb"]

    def proprio(self) -> np.ndarray:
        """(15,) float32: end-effector position (3), quaternion (4), gripper width (1), arm joints (7)."""
        position, rotation = self.ik.site_pose(self.data)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rotation.reshape(-1))
        width = self.data.qpos[self._finger_qpos].sum()
        return np.concatenate([position, quat, [width], self.data.qpos[self._arm_qpos]]).astype(np.float32)

    def _info(self) -> dict[str, Any]:
        return {
            "proprio": self.proprio(),
            "object_state": self.objects.object_state(self.data),
            "events": dict(self._events),
            "contact": self.objects.in_contact(self.data, self.target),
            "gripper_closed": self._gripper_closed,
            "interventions": int(self.interventions),
            "reset_target": self._reset_target.astype(np.float32),
            "t": self._t,
        }

    @property
    def gripper_is_closed(self) -> bool:
        """Whether the fingers are commanded shut (the gripper command's state, ``ControllerConfig.gripper_deadband``)."""
        return self._gripper_closed

    @property
    def reset_target(self) -> np.ndarray:
        """Where this episode's reset aimed the end effector (world frame)."""
        return self._reset_target.copy()

    def ee_position(self) -> np.ndarray:
        return self.ik.site_pose(self.data)[0]

    def part_position(self, label: str) -> np.ndarray:
        """Ground-truth centre of an object's prior part: its largest geom (a handle's bar, the pot's lid)."""
        geoms = self.objects.prior_geoms[label]
        largest = geoms[np.argmax(np.prod(self.model.geom_size[geoms][:, :2] + 1e-3, axis=1))]
        return self.data.geom_xpos[largest].copy()

    # ----------------------------------------------------------------------------------- cameras
    def _size(self, size: int | tuple[int, int] | None) -> tuple[int, int]:
        if size is None:
            return self.image_size, self.image_size
        if isinstance(size, (int, np.integer)):
            return int(size), int(size)
        return int(size[0]), int(size[1])

    def render_camera(self, name: str, size: int | tuple[int, int] | None = None, depth: bool = False,
                      segmentation: bool = False, pretty: bool = False) -> dict[str, np.ndarray]:
        """{"rgb": (H, W, 3) uint8, "depth": (H, W) float32 metres, "segmentation": (H, W) int32 geom ids}."""
        assert name in self.cameras, f"camera must be one of {self.cameras}, got {name!r}"
        height, width = self._size(size)
        return self.renderer.render(self.data, name, height, width, depth, segmentation, pretty)

    def camera_intrinsics(self, name: str, size: int | tuple[int, int] | None = None) -> CameraIntrinsics:
        height, width = self._size(size)
        return self.renderer.intrinsics(self.data, name, height, width)

    def camera_frame(self, name: str, size: int | tuple[int, int] | None = None) -> CameraFrame:
        """One camera's RGB-D frame with its intrinsics and the segmentation render (for the priors)."""
        rendered = self.render_camera(name, size, depth=True, segmentation=True)
        return CameraFrame(name, rendered["rgb"], rendered["depth"], self.camera_intrinsics(name, size),
                           rendered["segmentation"])

    def prior_frames(self, config: priors.PriorConfig | None = None) -> list[CameraFrame]:
        """The frames the visual prior detects in: the policy camera's, and the other camera's when
        ``config`` (default: this kitchen's ``prior_config``) fuses both."""
        config = config or self.prior_config
        cameras = self.cameras if config.both_cameras else (self.policy_camera,)
        return [self.camera_frame(camera, config.size) for camera in cameras]

    def robot_mask(self, camera: str | None = None, size: int | tuple[int, int] | None = None) -> np.ndarray:
        """Ground truth bool (H, W): pixels showing the robot."""
        ids = self.render_camera(camera or self.policy_camera, size, segmentation=True)["segmentation"]
        return np.isin(ids, self.objects.robot_geoms)

    def object_masks(self, camera: str | None = None, size: int | tuple[int, int] | None = None,
                     part: str = "whole") -> dict[str, np.ndarray]:
        """Ground truth bool (H, W) per object label: the moving part ("whole") or the prior part ("prior")."""
        assert part in ("whole", "prior"), part
        ids = self.render_camera(camera or self.policy_camera, size, segmentation=True)["segmentation"]
        geoms = self.objects.geoms if part == "whole" else self.objects.prior_geoms
        return {label: np.isin(ids, geoms[label]) for label in self.objects.labels}

    # ----------------------------------------------------------------------------------- state
    def get_state(self) -> np.ndarray:
        """Snapshot (float64 vector) of the physics and the episode's bookkeeping; see ``set_state``."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.zeros(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, physics, spec)
        success_step = float(self._events.get("step", -1)) if self._events["success"] else -1.0
        bookkeeping = [self._t, self.interventions, success_step]
        return np.concatenate([bookkeeping, self._start_state, self._reset_target, physics])

    def set_state(self, snapshot: np.ndarray) -> None:
        """Restore a ``get_state`` snapshot exactly (same frames and dynamics from there on)."""
        snapshot = np.asarray(snapshot, dtype=np.float64)
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        size = 3 + self.objects.state_size + 3 + mujoco.mj_stateSize(self.model, spec)
        assert snapshot.shape == (size,), (snapshot.shape, size)
        t, interventions, success_step = snapshot[:3]
        start = 3 + self.objects.state_size
        self._t, self.interventions = int(t), int(interventions)
        self._start_state = snapshot[3:start].astype(np.float32)
        self._reset_target = snapshot[start:start + 3].copy()
        mujoco.mj_setState(self.model, self.data, snapshot[start + 3:], spec)
        mujoco.mj_forward(self.model, self.data)
        self._events = {"success": False, "event": None}
        if success_step >= 0:
            self._events = {**oracle.judge(self.target, self._start_state, self.objects.object_state(self.data)),
                            "success": True, "step": int(success_step)}
        self._fresh = False

    def randomize_arm(self, rng: np.random.Generator, near_objects: bool) -> None:
        """Teleport the arm to a random reachable pose: near one of the objects' parts, or anywhere in the
        workspace; random gripper opening. Objects are not moved (for segmenter training data)."""
        if near_objects:
            label = self.objects.labels[rng.integers(len(self.objects.labels))]
            position = self.part_position(label) + np.array(layout.OBJECTS[label].standoff) * rng.uniform(0.6, 1.5)
            position = position + rng.uniform(-0.05, 0.05, size=3)
            orientation = layout.OBJECTS[label].reset_orientation
        else:
            position = rng.uniform(WORKSPACE_RESET_LOW, WORKSPACE_RESET_HIGH)
            orientation = "down"
        position = np.clip(position, layout.WORKSPACE_LOW, layout.WORKSPACE_HIGH)
        arm = self.solve_reset(position, orientation)
        arm = np.clip(arm + rng.normal(0.0, 0.08, size=7), self.ik.lower, self.ik.upper)
        self._place_arm(arm, gripper=float(rng.uniform(0.0, GRIPPER_OPEN)))

    def randomize_objects(self, rng: np.random.Generator) -> None:
        """Put every object in a random but valid state (doors anywhere in range, free bodies resting
        somewhere plausible) and let it settle (for segmenter training data)."""
        for index, item in enumerate(self.objects.layouts):
            values = self.data.qpos[self.objects.qpos_slices[index]]
            if item.kind in ("hinge", "slide"):
                low, high = self.model.joint(item.joint).range
                values[0] = rng.uniform(low, low + 0.8 * (high - low))
                continue
            initial = self._initial_qpos[self.objects.qpos_slices[index]]
            values[:] = initial
            if item.label == "pan" and rng.random() < 0.5:
                continue  # stays on its peg
            yaw = rng.uniform(-np.pi, np.pi)
            quat = np.zeros(4)
            mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 0.0, 1.0]), yaw)
            if item.label == "pan":  # lying flat on the stove
                flat = np.zeros(4)
                mujoco.mju_axisAngle2Quat(flat, np.array([1.0, 0.0, 0.0]), np.pi / 2)
                mujoco.mju_mulQuat(quat, quat, flat)
                values[:3] = [rng.uniform(-0.15, 0.15), rng.uniform(0.55, 0.75), layout.STOVE_TOP_Z + 0.03]
            else:
                values[:2] = initial[:2] + rng.uniform(-0.08, 0.08, size=2)
                values[2] = initial[2] + 0.005
            values[3:7] = quat
        self.data.qvel[:] = 0.0
        self._hold_arm()
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_step(self.model, self.data, nstep=150)
        mujoco.mj_forward(self.model, self.data)
