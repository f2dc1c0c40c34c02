"""Synthetic kitchen-like frames with exact robot and object masks, for tests that need no simulator."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SIZE = 128


@dataclass
class Scene:
    """A drawable scene: a textured background, coloured boxes (objects) and a jointed grey arm."""

    background: np.ndarray
    boxes: list[tuple[int, int, int, int, tuple[int, int, int]]]
    arm_angles: tuple[float, float, float]
    gripper_open: bool = True


def make_scene(rng: np.random.Generator) -> Scene:
    ys, xs = np.mgrid[0:SIZE, 0:SIZE].astype(np.float32)
    base = rng.uniform(120, 200, size=3)
    gradient = (ys / SIZE)[..., None] * rng.uniform(-40, 40, size=3)
    grain = cv2.GaussianBlur(rng.normal(0, 12, (SIZE, SIZE, 1)).astype(np.float32), (0, 0), 2)[..., None]
    background = np.clip(base + gradient + grain, 0, 255).astype(np.uint8)
    boxes = []
    for _ in range(3):
        width, height = rng.integers(14, 30, size=2)
        x, y = rng.integers(4, SIZE - 34, size=2)
        colour = tuple(int(c) for c in rng.choice([30, 90, 200, 240], size=3))
        boxes.append((int(x), int(y), int(width), int(height), colour))
    angles = tuple(float(a) for a in rng.uniform(-1.2, 1.2, size=3))
    return Scene(background, boxes, angles, bool(rng.random() < 0.5))


def _arm_points(angles: tuple[float, float, float]) -> list[tuple[int, int]]:
    points = [(SIZE // 2, SIZE - 2)]
    heading = -np.pi / 2
    for angle, length in zip(angles, (40, 32, 20), strict=True):
        heading += angle
        x, y = points[-1]
        points.append((int(x + length * np.cos(heading)), int(y + length * np.sin(heading))))
    return points


def render(scene: Scene) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """-> frame (H, W, 3) uint8, robot mask (H, W) bool, object masks {"box0": (H, W) bool, ...}."""
    frame = scene.background.copy()
    objects = {}
    for index, (x, y, width, height, colour) in enumerate(scene.boxes):
        cv2.rectangle(frame, (x, y), (x + width, y + height), colour, thickness=-1)
        mask = np.zeros((SIZE, SIZE), np.uint8)
        cv2.rectangle(mask, (x, y), (x + width, y + height), 1, thickness=-1)
        objects[f"box{index}"] = mask > 0
    robot = np.zeros((SIZE, SIZE), np.uint8)
    points = _arm_points(scene.arm_angles)
    for start, end, thickness in zip(points[:-1], points[1:], (9, 7, 5), strict=True):
        cv2.line(robot, start, end, 1, thickness)
    tip = points[-1]
    finger = 5 if scene.gripper_open else 2
    cv2.line(robot, (tip[0] - finger, tip[1]), (tip[0] - finger, tip[1] - 7), 1, 3)
    cv2.line(robot, (tip[0] + finger, tip[1]), (tip[0] + finger, tip[1] - 7), 1, 3)
    shade = np.linspace(170, 235, SIZE, dtype=np.float32)[None, :, None]
    frame = np.where(robot[..., None] > 0, np.broadcast_to(shade, frame.shape), frame).astype(np.uint8)
    for mask in objects.values():
        mask &= robot == 0
    return frame, robot > 0, objects


def segmentation_set(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` random scenes -> frames (N, H, W, 3) uint8 and robot masks (N, H, W) bool."""
    rng = np.random.default_rng(seed)
    frames, masks = [], []
    for _ in range(count):
        frame, robot, _ = render(make_scene(rng))
        frames.append(frame)
        masks.append(robot)
    return np.stack(frames), np.stack(masks)
