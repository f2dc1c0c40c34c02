"""Offscreen rendering of the kitchen cameras: fast policy frames, nicer frames for people, depth and segmentation."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a rendered image (pixels) and the camera's world pose (OpenCV-style frame)."""

    fx: float
    fy: float
    cx: float
    cy: float
    position: np.ndarray  # (3,) world
    rotation: np.ndarray  # (3, 3) camera-to-world, columns x right, y down, z forward


class KitchenRenderer:
    """One cached ``mujoco.Renderer`` per (size, quality). Policy frames (and their depth and
    segmentation) have shadows, reflections and multisampling off and draw the arm's coarse meshes,
    for speed; ``pretty`` frames keep all of it and the detailed arm."""

    def __init__(self, model: mujoco.MjModel):
        from core.kitchen.scene import POLICY_GEOM_GROUPS

        self.model = model
        self._renderers: dict[tuple[int, int, bool], mujoco.Renderer] = {}
        self._policy_option = mujoco.MjvOption()
        self._policy_option.geomgroup[:] = POLICY_GEOM_GROUPS

    def _renderer(self, height: int, width: int, pretty: bool) -> mujoco.Renderer:
        key = (height, width, pretty)
        if key not in self._renderers:
            # offsamples is read when the GL context is made, so set it per renderer.
            self.model.vis.quality.offsamples = 4 if pretty else 0
            renderer = mujoco.Renderer(self.model, height=height, width=width)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = pretty
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = pretty
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = pretty
            self._renderers[key] = renderer
        return self._renderers[key]

    def render(self, data: mujoco.MjData, camera: str, height: int, width: int, depth: bool = False,
               segmentation: bool = False, pretty: bool = False) -> dict[str, np.ndarray]:
        """``rgb`` (H, W, 3) uint8, and when asked ``depth`` (H, W) float32 metres (pixels that see no
        geometry read the far clipping distance) and ``segmentation`` (H, W) int32 geom ids (-1: none)."""
        renderer = self._renderer(height, width, pretty)
        renderer.update_scene(data, camera=camera, scene_option=None if pretty else self._policy_option)
        result = {"rgb": renderer.render().copy()}
        if depth:
            renderer.enable_depth_rendering()
            result["depth"] = renderer.render().astype(np.float32)
            renderer.disable_depth_rendering()
        if segmentation:
            renderer.enable_segmentation_rendering()
            ids = renderer.render()
            renderer.disable_segmentation_rendering()
            geom_ids = np.where(ids[..., 1] == mujoco.mjtObj.mjOBJ_GEOM, ids[..., 0], -1).astype(np.int32)
            result["segmentation"] = geom_ids
        return result

    def intrinsics(self, data: mujoco.MjData, camera: str, height: int, width: int) -> CameraIntrinsics:
        """Intrinsics for an image of this size and the camera's pose, for back-projecting depth."""
        index = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        assert index >= 0, f"no camera {camera!r}"
        fovy = np.deg2rad(self.model.cam_fovy[index])
        focal = 0.5 * height / np.tan(fovy / 2)
        # MuJoCo cameras look along -z with y up; flip y and z to get the usual x right, y down, z forward.
        rotation = data.cam_xmat[index].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        return CameraIntrinsics(focal, focal, (width - 1) / 2, (height - 1) / 2, data.cam_xpos[index].copy(), rotation)

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
