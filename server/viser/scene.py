"""The kitchen in the Viser view: the mjviser mirror, clickable objects, the policy camera with masks, the prior."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

import mujoco
import numpy as np
import viser
from mjviser import ViserMujocoScene

from core.kitchen import KITCHENS, AlanKitchenEnv
from core.kitchen.layout import CAMERAS
from core.kitchen.objects import SceneObjects
from core.kitchen.priors import PriorConfig, detect_points, locate
from core.kitchen.scene import ARM_JOINTS, FINGER_JOINTS

log = logging.getLogger("alan.viser")
T = TypeVar("T")

MASK_COLOURS = np.array([[230, 57, 70], [42, 157, 143], [233, 196, 106], [69, 123, 157]], dtype=np.float32)
"""Overlay colour of each object of a kitchen, in KITCHENS order (the last one is spare)."""


def overlay_masks(rgb: np.ndarray, masks: dict[str, np.ndarray], labels: tuple[str, ...], picked: str | None) -> np.ndarray:
    """The camera image with each object's mask tinted in its colour; the picked one more strongly."""
    assert rgb.ndim == 3 and rgb.shape[2] == 3 and rgb.dtype == np.uint8, (rgb.shape, rgb.dtype)
    image = rgb.astype(np.float32)
    for position, label in enumerate(labels):
        mask = masks.get(label)
        if mask is None or not mask.any():
            continue
        assert mask.shape == rgb.shape[:2], (mask.shape, rgb.shape)
        alpha = 0.65 if label == picked else 0.3
        image[mask] = (1.0 - alpha) * image[mask] + alpha * MASK_COLOURS[position % len(MASK_COLOURS)]
    return image.clip(0, 255).astype(np.uint8)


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


class KitchenScene:
    """One kitchen mirrored in a Viser server: robot and objects, per-object click picking, the prior.

    ``show_record`` poses the mirror from a stored step (proprioception and object state), so the view
    never touches the sampler's simulation; ``pick`` highlights an object, renders its point cloud and
    the arm's reset target, and calls ``on_pick`` so that the panels use it as the mask of new runs.

    An EGL context belongs to the thread that made it current, and viser runs callbacks on a pool, so
    the scene's own env lives on one render thread: ``call`` runs a function there and waits for it.
    """

    def __init__(self, server: viser.ViserServer, kitchen: str, on_pick: Callable[[str], None], image_size: int = 128) -> None:
        assert kitchen in KITCHENS, f"unknown kitchen {kitchen!r}; known: {sorted(KITCHENS)}"
        self.server = server
        self.kitchen = kitchen
        self.labels: tuple[str, ...] = tuple(KITCHENS[kitchen])
        self.on_pick = on_pick
        self.lock = threading.RLock()
        self._render_thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"alan-viser-render-{kitchen}")
        self.env = self.call(self._make_env, kitchen, image_size)
        self.model: mujoco.MjModel = self.env.model
        self.data: mujoco.MjData = self.env.data
        # The mirror has its own MjData: posing it from records never disturbs the env used for renders.
        self.mirror = mujoco.MjData(self.model)
        self.mirror.qpos[:] = self.data.qpos
        mujoco.mj_kinematics(self.model, self.mirror)
        self.objects = self.env.objects
        self.picked: str | None = None
        self.scene = ViserMujocoScene(server, self.model, num_envs=1)
        self.scene.camera_tracking_enabled = False
        self.scene.update_from_mjdata(self.mirror)
        # Start the operator's eye behind the policy camera, a little farther back, on the same look-at.
        camera = next(c for c in CAMERAS[kitchen] if c.name == self.env.policy_camera)
        eye, lookat = np.array(camera.pos), np.array(camera.lookat)
        server.initial_camera.position = tuple(lookat + 1.4 * (eye - lookat))
        server.initial_camera.look_at = tuple(lookat)
        server.initial_camera.up = (0.0, 0.0, 1.0)
        self._attach_picking()
        self.prior_nodes: list[viser.SceneNodeHandle] = []

    def _make_env(self, kitchen: str, image_size: int) -> AlanKitchenEnv:
        env = AlanKitchenEnv(kitchen=kitchen, target=self.labels[0], image_size=image_size)
        env.reset(seed=0)
        return env

    def call(self, function: Callable[..., T], *args: Any) -> T:
        """Run ``function(*args)`` on the scene's render thread (where its env renders) and return the result."""
        return self._render_thread.submit(function, *args).result()

    def _attach_picking(self) -> None:
        """Every mesh handle that draws only bodies of one object picks that object when clicked."""
        owner = {int(self.model.geom_bodyid[geom]): label for label, geoms in self.objects.geoms.items() for geom in geoms}
        self.pick_handles: dict[str, list[viser.BatchedGlbHandle | viser.GlbHandle]] = {label: [] for label in self.labels}
        for group in self.scene._mesh_groups:
            labels = {owner.get(int(body)) for body in group.body_ids}
            label = labels.pop() if len(labels) == 1 else None
            if label is not None:
                self._bind_click(group.handle, label)
        for (body, _group, _sub), handle in self.scene._fixed_geom_handles.items():
            if int(body) in owner:
                self._bind_click(handle, owner[int(body)])
        missing = [label for label, handles in self.pick_handles.items() if not handles]
        assert not missing, f"objects without a clickable mesh in {self.kitchen}: {missing}"

    def _bind_click(self, handle: viser.BatchedGlbHandle | viser.GlbHandle, label: str) -> None:
        self.pick_handles[label].append(handle)

        @handle.on_click
        def _(_event: viser.SceneNodePointerEvent) -> None:
            self.pick(label)

    def _sync_env(self) -> None:
        """Put the rendering env at the mirror's pose (the caller holds the lock)."""
        self.data.qpos[:] = self.mirror.qpos
        mujoco.mj_forward(self.model, self.data)

    def pick(self, label: str) -> dict[str, np.ndarray]:
        """Make ``label`` the picked object: show its point cloud and the arm's reset target; returns both.

        Both come from the kitchen's own prior code (detector, back-projection, ``locate``), so the view
        shows the reset that a new run of this object will use (before its per-episode jitter).
        """
        assert label in self.labels, f"{label!r} is not an object of {self.kitchen}: {self.labels}"
        with self.lock:
            self.picked = label
            points, target = self.call(self._prior, label)
            for node in self.prior_nodes:
                node.remove()
            red, green, blue = (int(c) for c in MASK_COLOURS[self.labels.index(label)])
            colour = (red, green, blue)
            self.prior_nodes = [
                self.server.scene.add_point_cloud("/prior/points", points, colors=colour, point_size=0.01),
                self.server.scene.add_icosphere("/prior/reset_target", radius=0.03, color=(255, 255, 255), position=target),
                self.server.scene.add_label(
                    "/prior/reset_label", f"reset target ({label})", position=target + np.array([0.0, 0.0, 0.06], dtype=np.float32)
                ),
            ]
        self.on_pick(label)
        return {"points": points, "reset_target": target}

    def _prior(self, label: str) -> tuple[np.ndarray, np.ndarray]:
        """(points (N, 3), reset target (3,)) of ``label`` at the mirror's pose; on the render thread."""
        self._sync_env()
        frames = self.env.prior_frames(PriorConfig())
        points = np.concatenate([detect_points(frame, self.env.detector, label) for frame in frames]).astype(np.float32)
        assert len(points) > 0, f"no camera's detector sees {label!r}"
        prior = locate(frames, label, self.env.detector)
        assert prior is not None, f"no prior for {label!r}"
        return points, (prior.centre + prior.standoff).astype(np.float32)

    def _camera(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        self._sync_env()
        frame = self.env.camera_frame(self.env.policy_camera)
        return frame.rgb, dict(self.env.detector.detect(frame))

    def camera_image(self) -> np.ndarray:
        """The policy camera's view of the mirror with the detector's masks overlaid (the picked one stronger)."""
        with self.lock:
            rgb, masks = self.call(self._camera)
        return overlay_masks(rgb, masks, self.labels, self.picked)

    def show_record(self, proprio: np.ndarray, object_state: np.ndarray) -> None:
        """Pose the mirror at one stored step and send it to the browsers."""
        with self.lock:
            pose_from_record(self.model, self.objects, self.mirror, proprio, object_state)
            mujoco.mj_kinematics(self.model, self.mirror)
            self.scene.update_from_mjdata(self.mirror)

    def remove(self) -> None:
        """Take this kitchen out of the Viser scene (before showing another one)."""
        with self.lock:
            for node in self.prior_nodes:
                node.remove()
            self.server.scene.reset()
            self.call(self.env.close)
        self._render_thread.shutdown(wait=True)
