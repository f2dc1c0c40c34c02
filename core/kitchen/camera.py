"""One camera's view as the visual priors read it: RGB-D, intrinsics and pose, and the simulator's segmentation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.kitchen.render import CameraIntrinsics


@dataclass(frozen=True)
class CameraFrame:
    """What a detector and the back-projection need from one camera, not the kitchen that rendered it.

    rgb (H, W, 3) uint8; depth (H, W) float32 metres; intrinsics of this image size with the camera's
    world pose; segmentation (H, W) int32 geom ids where a simulator rendered them (-1: none), None
    from a real camera.
    """

    camera: str
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: CameraIntrinsics
    segmentation: np.ndarray | None = None

    def __post_init__(self) -> None:
        assert self.rgb.shape[:2] == self.depth.shape, (self.rgb.shape, self.depth.shape)
        assert self.segmentation is None or self.segmentation.shape == self.depth.shape, self.segmentation.shape
