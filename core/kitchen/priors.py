"""Visual priors (paper, Leveraging Visual Priors): object masks -> world point cloud -> end-effector reset target."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from core.kitchen import layout
from core.kitchen.camera import CameraFrame
from core.kitchen.objects import SceneObjects
from core.kitchen.render import CameraIntrinsics


class ObjectDetector(Protocol):
    """Anything that finds labelled instance masks in a camera's RGB(-D) frame (Detic on the real robot)."""

    def detect(self, frame: CameraFrame) -> list[tuple[str, np.ndarray]]:
        """(label, bool (H, W) mask) pairs for the objects found in ``frame.rgb`` (H, W, 3) uint8."""
        ...


class SimObjectDetector:
    """The simulation's stand-in for Detic: masks come from the frame's MuJoCo segmentation render, one
    per object, covering its graspable part (a door's or the pan's handle, the knife's handle, the
    pot's body)."""

    def __init__(self, objects: SceneObjects):
        self.objects = objects

    def detect(self, frame: CameraFrame) -> list[tuple[str, np.ndarray]]:
        assert frame.segmentation is not None, "the simulation's detector reads the segmentation render"
        masks = {label: np.isin(frame.segmentation, self.objects.prior_geoms[label]) for label in self.objects.labels}
        return [(label, mask) for label, mask in masks.items() if mask.any()]


def mask_to_point_cloud(mask: np.ndarray, depth: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """World-frame points (N, 3) of the mask's pixels, back-projected with depth (metres) and the camera."""
    assert mask.shape == depth.shape, (mask.shape, depth.shape)
    rows, cols = np.nonzero(mask & np.isfinite(depth) & (depth > 0))
    z = depth[rows, cols].astype(np.float64)
    x = (cols - intrinsics.cx) / intrinsics.fx * z
    y = (rows - intrinsics.cy) / intrinsics.fy * z
    camera_points = np.stack([x, y, z], axis=1)
    return camera_points @ intrinsics.rotation.T + intrinsics.position


@dataclass(frozen=True)
class PriorConfig:
    """How a mask becomes a reset target: the image size to detect in (None: the env's image size),
    whether to fuse both cameras' point clouds (one view only sees an object's near side), the jitter.
    The kitchen renders the frames this asks for (``AlanKitchenEnv.prior_frames``)."""

    size: int | None = None
    both_cameras: bool = True
    jitter: float = 0.01  # metres, uniform per axis


@dataclass(frozen=True)
class PriorTarget:
    """A chosen mask's point-cloud centre and the reset target derived from it (world frame)."""

    label: str
    centre: np.ndarray
    standoff: np.ndarray
    points: int

    def reset_target(self, rng: np.random.Generator, jitter: float) -> np.ndarray:
        """Centre + stand-off + uniform jitter: where the end effector starts an episode."""
        return self.centre + self.standoff + rng.uniform(-jitter, jitter, size=3)


def detect_points(frame: CameraFrame, detector: ObjectDetector, label: str) -> np.ndarray:
    """World points (N, 3) of ``label``'s mask as ``detector`` finds it in one camera's RGB-D frame."""
    found = dict(detector.detect(frame))
    if label not in found:
        return np.zeros((0, 3))
    return mask_to_point_cloud(found[label], frame.depth, frame.intrinsics)


def locate(frames: Sequence[CameraFrame], label: str, detector: ObjectDetector,
           required: bool = True) -> PriorTarget | None:
    """Detect ``label`` in each camera's frame (see ``PriorConfig``), back-project the masks into one
    world point cloud, and take its centre. None when no camera sees it and not ``required`` (a fully
    opened door can hide its handle from both cameras)."""
    points = np.concatenate([detect_points(frame, detector, label) for frame in frames])
    if not required and len(points) == 0:
        return None
    assert len(points) > 0, f"no camera's detector found {label!r}"
    standoff = np.array(layout.OBJECTS[label].standoff)
    return PriorTarget(label, point_cloud_centre(points), standoff, len(points))


def point_cloud_centre(points: np.ndarray) -> np.ndarray:
    """Centre of the cloud's robust bounding box (2nd to 98th percentile per axis). Unlike the mean it
    is not dragged towards whichever end of an object the arm or the viewpoint leaves visible."""
    assert points.ndim == 2 and points.shape[1] == 3, points.shape
    low, high = np.percentile(points, [2, 98], axis=0)
    return (low + high) / 2
