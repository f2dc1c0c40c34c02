"""The environment change metric f_c: a binary change image between two frames, robot masked out."""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

from core.change.segmenter import RobotSegmenter

Reference = Literal["first", "previous"]


@dataclass(frozen=True)
class ChangeConfig:
    """Every parameter of f_c, in the order the steps use them.

    image_blur_sigma: Gaussian blur (pixels, at the frame's size) applied to both frames before the
        pixel distance, so that specular glints, aliasing and soft shadow edges do not register.
    luminance_weight: weight of CIELAB lightness in the colour distance; below 1 the distance
        follows chroma more than brightness, which makes it robust to shading and shadows.
    pixel_scale: colour distance (CIELAB units) that alone makes a pixel count as changed.
    feature_levels: which encoder stages of the segmenter (0 = finest) provide Psi.
    feature_scale: cosine distance between Psi vectors that alone makes a pixel count as changed.
    threshold: the heuristic f sums pixel_distance / pixel_scale and feature_distance / feature_scale
        (both blurred by score_blur_sigma) and marks a pixel changed where the sum reaches this.
    score_blur_sigma: Gaussian blur of the combined score, which suppresses isolated responses.
    robot_dilation: pixels by which the union of the two frames' robot masks is grown before it is
        removed, so that the arm's outline, its shadow's core and mask errors at its border vanish.
    opening_size: side of the square structuring element of the morphological opening that removes
        specks left after thresholding (0 disables it).
    change_size: side of the output change image (the paper's 32).
    cell_fraction: share of a cell's pixels that must have changed for the cell to be set.

    The defaults were tuned against the simulator's truth (``alan change eval``) on the validation
    episodes of seed 5000 with the shipped segmenter; the CLI reports figures on other seeds.
    """

    image_blur_sigma: float = 1.0
    luminance_weight: float = 0.7
    pixel_scale: float = 4.0
    feature_levels: tuple[int, ...] = (0, 1)
    feature_scale: float = 1.0
    threshold: float = 1.0
    score_blur_sigma: float = 1.0
    robot_dilation: int = 2
    opening_size: int = 3
    change_size: int = 32
    cell_fraction: float = 0.25


def reference_indices(count: int, reference: Reference) -> np.ndarray:
    """The index of the frame each frame is compared with: x_0 for "first", x_{t-1} for "previous"
    (x_0 is compared with itself, so c_0 is empty under both conventions)."""
    if reference == "first":
        return np.zeros(count, dtype=np.int64)
    if reference == "previous":
        return np.maximum(np.arange(count) - 1, 0)
    raise ValueError(f"reference must be 'first' or 'previous', got {reference!r}")


def _lab(frames: np.ndarray, config: ChangeConfig) -> np.ndarray:
    """Blurred CIELAB (N, H, W, 3) float32 with lightness already weighted."""
    out = np.empty(frames.shape, dtype=np.float32)
    for index, frame in enumerate(frames):
        image = frame.astype(np.float32) / 255.0
        if config.image_blur_sigma > 0:
            image = cv2.GaussianBlur(image, (0, 0), config.image_blur_sigma)
        out[index] = cv2.cvtColor(image, cv2.COLOR_RGB2LAB)
    out[..., 0] *= config.luminance_weight
    return out


def _feature_distance(
    features: list[torch.Tensor], references: np.ndarray, size: tuple[int, int], config: ChangeConfig
) -> np.ndarray:
    """Mean over the chosen levels of the cosine distance between Psi vectors, (N, H, W) float32."""
    index = torch.as_tensor(references, device=features[0].device)
    total = torch.zeros((len(references), 1, *size), device=features[0].device)
    for level in config.feature_levels:
        unit = F.normalize(features[level], dim=1)
        distance = 1.0 - (unit * unit[index]).sum(dim=1, keepdim=True)
        total += F.interpolate(distance, size=size, mode="bilinear", align_corners=False)
    return (total[:, 0] / len(config.feature_levels)).cpu().numpy()


def to_cells(change: np.ndarray, size: int, cell_fraction: float) -> np.ndarray:
    """Full-size bool (N, H, W) -> (N, size, size) bool: a cell is set where ``cell_fraction`` of it is."""
    cells = np.stack(
        [cv2.resize(image.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA) for image in change]
    )
    return cells >= cell_fraction - 1e-6


def change_from_parts(
    frames: np.ndarray,
    robot_masks: np.ndarray,
    features: list[torch.Tensor],
    config: ChangeConfig,
    reference: Reference = "first",
) -> np.ndarray:
    """f_c for every frame of a trajectory against its reference, from precomputed robot masks and
    Psi features. Returns (N, C, C) bool; see ``change_images``."""
    count, height, width = frames.shape[:3]
    assert frames.shape == (count, height, width, 3) and frames.dtype == np.uint8, (frames.shape, frames.dtype)
    assert robot_masks.shape == (count, height, width), (robot_masks.shape, frames.shape)
    references = reference_indices(count, reference)

    # Pixel distance in a shading-robust colour space
    lab = _lab(frames, config)
    pixel_distance = np.linalg.norm(lab - lab[references], axis=-1)

    # Distance between Psi features of the segmenter
    feature_distance = _feature_distance(features, references, (height, width), config)

    # The heuristic f: a weighted sum, blurred, thresholded
    score = pixel_distance / config.pixel_scale + feature_distance / config.feature_scale
    change = np.empty((count, height, width), dtype=bool)
    union = robot_masks | robot_masks[references]
    dilation = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * config.robot_dilation + 1,) * 2)
    opening = np.ones((config.opening_size, config.opening_size), np.uint8)
    for index in range(count):
        smooth = score[index]
        if config.score_blur_sigma > 0:
            smooth = cv2.GaussianBlur(smooth, (0, 0), config.score_blur_sigma)
        changed = (smooth >= config.threshold).astype(np.uint8)

        # Mask the robot out of both frames
        robot = union[index].astype(np.uint8)
        if config.robot_dilation > 0:
            robot = cv2.dilate(robot, dilation)
        changed[robot > 0] = 0

        # Clean up morphologically
        if config.opening_size > 1:
            changed = cv2.morphologyEx(changed, cv2.MORPH_OPEN, opening)
        change[index] = changed > 0
    change[references == np.arange(count)] = False

    # Downsample to the change image
    return to_cells(change, config.change_size, config.cell_fraction)


def change_images(
    frames: np.ndarray,
    segmenter: RobotSegmenter,
    config: ChangeConfig = ChangeConfig(),
    reference: Reference = "first",
    robot_masks: np.ndarray | None = None,
) -> np.ndarray:
    """c_t = f_c(x_t, x_0) (``reference="first"``, the default) or f_c(x_t, x_{t-1}) ("previous")
    for a whole trajectory: frames (T+1, H, W, 3) uint8 -> (T+1, C, C) bool, c_0 all False.

    The segmenter runs once over the batch for both the robot masks and Psi. ``robot_masks``
    (T+1, H, W) bool replaces the predicted masks (the simulator's ground truth, for validation).
    """
    predicted, features = segmenter.predict_with_features(frames)
    masks = predicted if robot_masks is None else np.asarray(robot_masks, dtype=bool)
    return change_from_parts(frames, masks, features, config, reference)


def change_image(
    x_i: np.ndarray, x_j: np.ndarray, segmenter: RobotSegmenter, config: ChangeConfig = ChangeConfig()
) -> np.ndarray:
    """f_c(x_i, x_j) for one pair of (H, W, 3) uint8 frames -> (C, C) bool."""
    assert x_i.shape == x_j.shape and x_i.ndim == 3, (x_i.shape, x_j.shape)
    return change_images(np.stack([x_j, x_i]), segmenter, config)[1]


def change_overlay_png(frame: np.ndarray, change: np.ndarray, alpha: float = 0.55) -> bytes:
    """The change image tinted red over the frame, as PNG bytes at the frame's size (for the UI)."""
    height, width = frame.shape[:2]
    assert frame.shape == (height, width, 3) and frame.dtype == np.uint8, (frame.shape, frame.dtype)
    assert change.ndim == 2, change.shape
    cells = cv2.resize(change.astype(np.uint8), (width, height), interpolation=cv2.INTER_NEAREST) > 0
    image = frame.astype(np.float32)
    image[cells] = (1.0 - alpha) * image[cells] + alpha * np.array([255.0, 32.0, 32.0])
    buffer = io.BytesIO()
    Image.fromarray(image.round().astype(np.uint8)).save(buffer, format="PNG")
    return buffer.getvalue()
