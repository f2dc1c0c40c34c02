"""The kitchen in the Viser view: one shared renderer per kitchen, and per browser the mjviser mirror, clickable objects and the prior."""

from __future__ import annotations

import copy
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
from core.kitchen.priors import PriorConfig, detect_points, locate
from core.kitchen.replay import pose_from_record

log = logging.getLogger("alan.viser")
T = TypeVar("T")

MASK_COLOURS = np.array([[230, 57, 70], [42, 157, 143], [233, 196, 106], [69, 123, 157]], dtype=np.float32)
"""Overlay colour of each object of a kitchen, in KITCHENS order (the last one is spare)."""

PREVIEW_SIZE = 384
"""Side of the mask preview in pixels: the policy camera rendered large enough to judge the picked mask."""


def mask_preview(rgb: np.ndarray, mask: np.ndarray | None, colour: np.ndarray) -> np.ndarray:
    """The camera image with one object's mask tinted in ``colour`` and outlined; the rest untouched."""
    assert rgb.ndim == 3 and rgb.shape[2] == 3 and rgb.dtype == np.uint8, (rgb.shape, rgb.dtype)
    image = rgb.astype(np.float32)
    if mask is not None and mask.any():
        assert mask.shape == rgb.shape[:2], (mask.shape, rgb.shape)
        image[mask] = 0.45 * image[mask] + 0.55 * colour
        # The outline: mask pixels with a neighbour outside it, so a thin handle stays visible.
        inner = mask.copy()
        inner[1:, :] &= mask[:-1, :]
        inner[:-1, :] &= mask[1:, :]
        inner[:, 1:] &= mask[:, :-1]
        inner[:, :-1] &= mask[:, 1:]
        image[mask & ~inner] = 255.0
    return image.clip(0, 255).astype(np.uint8)


def mask_closeup(image: np.ndarray, mask: np.ndarray | None, size: int, least: int = 64) -> np.ndarray:
    """A ``size`` x ``size`` close-up of ``image`` around the mask (its box with as much margin again, at least
    ``least`` pixels a side), so a thin handle fills the view; the whole image when there is no mask."""
    from PIL import Image

    height, width = image.shape[:2]
    if mask is None or not mask.any():
        box = (0, 0, width, height)
    else:
        rows, cols = np.nonzero(mask)
        side = min(max(least, 2 * int(np.ptp(rows) + 1), 2 * int(np.ptp(cols) + 1)), height, width)
        top = int(np.clip((rows.min() + rows.max()) // 2 - side // 2, 0, height - side))
        left = int(np.clip((cols.min() + cols.max()) // 2 - side // 2, 0, width - side))
        box = (left, top, left + side, top + side)
    return np.asarray(Image.fromarray(image).crop(box).resize((size, size), Image.Resampling.BICUBIC))


class KitchenRenderer:
    """One kitchen's env, shared by every browser: the priors and camera images of any pose of it.

    An EGL context belongs to the thread that made it current, and viser runs callbacks on a pool, so
    the env lives on one render thread: ``call`` runs a function there and waits for it (which also
    serialises the browsers' renders).
    """

    def __init__(self, kitchen: str, image_size: int = 128) -> None:
        assert kitchen in KITCHENS, f"unknown kitchen {kitchen!r}; known: {sorted(KITCHENS)}"
        self.kitchen = kitchen
        self.labels: tuple[str, ...] = tuple(KITCHENS[kitchen])
        self._render_thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"alan-viser-render-{kitchen}")
        self.env = self.call(self._make_env, kitchen, image_size)
        self.model: mujoco.MjModel = self.env.model
        self.objects = self.env.objects
        self._initial_qpos = self.env.data.qpos.copy()

    def _make_env(self, kitchen: str, image_size: int) -> AlanKitchenEnv:
        env = AlanKitchenEnv(kitchen=kitchen, target=self.labels[0], image_size=image_size)
        env.reset(seed=0)
        return env

    def call(self, function: Callable[..., T], *args: Any) -> T:
        """Run ``function(*args)`` on the render thread (where the env renders) and return the result."""
        return self._render_thread.submit(function, *args).result()

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Where a browser's eye starts: (eye, look-at) behind the policy camera, a little farther back."""
        camera = next(c for c in CAMERAS[self.kitchen] if c.name == self.env.policy_camera)
        eye, lookat = np.array(camera.pos), np.array(camera.lookat)
        return lookat + 1.4 * (eye - lookat), lookat

    def initial_qpos(self) -> np.ndarray:
        """The kitchen as it resets (what a browser shows until it watches a run)."""
        return self._initial_qpos.copy()

    def _pose(self, qpos: np.ndarray) -> None:
        self.env.data.qpos[:] = qpos
        mujoco.mj_forward(self.model, self.env.data)

    def prior(self, label: str, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(points (N, 3), reset target (3,)) of ``label`` with the kitchen at ``qpos``.

        Both come from the kitchen's own prior code (detector, back-projection, ``locate``), so the view
        shows the reset that a new run of this object will use (before its per-episode jitter).
        """
        assert label in self.labels, f"{label!r} is not an object of {self.kitchen}: {self.labels}"
        return self.call(self._prior, label, qpos)

    def _prior(self, label: str, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._pose(qpos)
        frames = self.env.prior_frames(PriorConfig())
        points = np.concatenate([detect_points(frame, self.env.detector, label) for frame in frames]).astype(np.float32)
        assert len(points) > 0, f"no camera's detector sees {label!r}"
        prior = locate(frames, label, self.env.detector)
        assert prior is not None, f"no prior for {label!r}"
        return points, (prior.centre + prior.standoff).astype(np.float32)

    def camera(self, qpos: np.ndarray, size: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The policy camera's RGB at ``size`` x ``size`` with the detector's masks, the kitchen at ``qpos``."""
        return self.call(self._camera, qpos, size)

    def _camera(self, qpos: np.ndarray, size: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        self._pose(qpos)
        frame = self.env.camera_frame(self.env.policy_camera, size)
        return frame.rgb, dict(self.env.detector.detect(frame))

    def close(self) -> None:
        self.call(self.env.close)
        self._render_thread.shutdown(wait=True)


class KitchenScene:
    """One kitchen mirrored for one browser (a ``viser.ClientHandle``; a ``viser.ViserServer`` shows it to all):
    robot and objects, per-object click picking, the prior.

    ``show_record`` poses the mirror from a stored step (proprioception and object state), so the view
    never touches the sampler's simulation; ``pick`` highlights an object, shows its point cloud and the
    arm's reset target, and calls ``on_pick`` so that the panels use it as the mask of new runs.
    """

    def __init__(self, target: viser.ClientHandle | viser.ViserServer, renderer: KitchenRenderer,
                 on_pick: Callable[[str], None]) -> None:
        self.target = target
        self.renderer = renderer
        self.kitchen = renderer.kitchen
        self.labels = renderer.labels
        self.objects = renderer.objects
        self.on_pick = on_pick
        self.lock = threading.RLock()
        # mjviser rescales the model's overlay sizes when it builds a scene: each browser gets its own copy.
        self.model: mujoco.MjModel = copy.deepcopy(renderer.model)
        # The mirror has its own MjData: posing it from records never disturbs the shared renderer.
        self.mirror = mujoco.MjData(self.model)
        self.mirror.qpos[:] = renderer.initial_qpos()
        mujoco.mj_kinematics(self.model, self.mirror)
        self.picked: str | None = None
        # mjviser only uses the .scene, .atomic() and .flush() that a client handle shares with the server.
        self.scene = ViserMujocoScene(target, self.model, num_envs=1)
        self.scene.camera_tracking_enabled = False
        self.scene.update_from_mjdata(self.mirror)
        self._attach_picking()
        self.prior_nodes: list[viser.SceneNodeHandle] = []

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

    def pick(self, label: str) -> dict[str, np.ndarray]:
        """Make ``label`` the picked object: show its point cloud and the arm's reset target; returns both."""
        assert label in self.labels, f"{label!r} is not an object of {self.kitchen}: {self.labels}"
        with self.lock:
            self.picked = label
            points, target = self.renderer.prior(label, self.mirror.qpos.copy())
            for node in self.prior_nodes:
                node.remove()
            red, green, blue = (int(c) for c in MASK_COLOURS[self.labels.index(label)])
            scene = self.target.scene
            self.prior_nodes = [
                scene.add_point_cloud("/prior/points", points, colors=(red, green, blue), point_size=0.01),
                scene.add_icosphere("/prior/reset_target", radius=0.03, color=(255, 255, 255), position=target),
                scene.add_label(
                    "/prior/reset_label", f"reset target ({label})", position=target + np.array([0.0, 0.0, 0.06], dtype=np.float32)
                ),
            ]
        self.on_pick(label)
        return {"points": points, "reset_target": target}

    def camera_image(self, size: int = PREVIEW_SIZE) -> tuple[np.ndarray, np.ndarray]:
        """The policy camera's view of the mirror at ``size`` with the picked object's mask (as the detector
        finds it), and a close-up of that mask at the same size."""
        with self.lock:
            picked = self.picked
            rgb, masks = self.renderer.camera(self.mirror.qpos.copy(), size)
        mask = masks.get(picked) if picked is not None else None
        colour = MASK_COLOURS[self.labels.index(picked)] if picked is not None else MASK_COLOURS[0]
        preview = mask_preview(rgb, mask, colour)
        return preview, mask_closeup(preview, mask, size)

    def show_record(self, proprio: np.ndarray, object_state: np.ndarray) -> None:
        """Pose the mirror at one stored step and send it to the browser."""
        with self.lock:
            pose_from_record(self.model, self.objects, self.mirror, proprio, object_state)
            mujoco.mj_kinematics(self.model, self.mirror)
            self.scene.update_from_mjdata(self.mirror)

    def remove(self) -> None:
        """Take this kitchen out of the browser's scene (before showing another one)."""
        with self.lock:
            for node in self.prior_nodes:
                node.remove()
            self.prior_nodes = []
            self.target.scene.reset()
