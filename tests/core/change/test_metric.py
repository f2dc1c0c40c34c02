"""The change metric f_c on synthetic scenes where the truth is known exactly."""

from __future__ import annotations

import copy
import io

import cv2
import numpy as np
import pytest
from PIL import Image

from core.change.metric import (
    ChangeConfig,
    change_image,
    change_images,
    change_overlay_png,
    reference_indices,
)
from tests.core.change.synthetic import make_scene, render


def _cells(mask: np.ndarray, size: int = 32) -> np.ndarray:
    """Full-size bool mask -> the cells it touches at least a quarter."""
    blocks = mask.reshape(size, mask.shape[0] // size, size, mask.shape[1] // size)
    return blocks.mean(axis=(1, 3)) >= 0.25


def _trajectory(seed: int, arm_steps: int, box_shift_at: int | None):
    """Frames where the arm turns a little every step and box 0 shifts 10 px at ``box_shift_at``."""
    start = make_scene(np.random.default_rng(seed))
    frames, robots, boxes = [], [], []
    for step in range(arm_steps):
        scene = copy.deepcopy(start)
        scene.arm_angles = tuple(angle + 0.15 * step for angle in start.arm_angles)
        if box_shift_at is not None and step >= box_shift_at:
            x, y, width, height, colour = scene.boxes[0]
            scene.boxes[0] = (x + 10, y, width, height, colour)
        frame, robot, objects = render(scene)
        frames.append(frame)
        robots.append(robot)
        boxes.append(objects["box0"])
    return np.stack(frames), np.stack(robots), np.stack(boxes)


def test_reference_indices() -> None:
    assert reference_indices(4, "first").tolist() == [0, 0, 0, 0]
    assert reference_indices(4, "previous").tolist() == [0, 0, 1, 2]
    with pytest.raises(ValueError):
        reference_indices(4, "last")


def test_identical_frames_show_no_change(untrained) -> None:
    frame, _, _ = render(make_scene(np.random.default_rng(0)))
    assert not change_image(frame, frame, untrained).any()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_robot_motion_alone_is_masked_out(untrained, seed: int) -> None:
    frames, robots, _ = _trajectory(seed, arm_steps=5, box_shift_at=None)
    change = change_images(frames, untrained, robot_masks=robots)
    assert change.shape == (5, 32, 32) and change.dtype == bool
    assert change.mean() < 0.01, change.sum(axis=(1, 2))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_moved_object_is_found_where_it_was_and_is(untrained, seed: int) -> None:
    frames, robots, boxes = _trajectory(seed, arm_steps=4, box_shift_at=2)
    change = change_images(frames, untrained, robot_masks=robots)
    assert not change[:2].any(), change[:2].sum(axis=(1, 2))
    # The metric removes the arm with a margin, so the truth leaves that margin out too
    size = 2 * ChangeConfig().robot_dilation + 1
    margin = cv2.dilate((robots[0] | robots[3]).astype(np.uint8), np.ones((size, size), np.uint8)) > 0
    truth = _cells((boxes[0] ^ boxes[3]) & ~margin)
    found = change[3]
    recall = (found & truth).sum() / truth.sum()
    # Blurring spreads a sharp edge into the neighbouring cell: precision allows one cell of slack
    near_truth = cv2.dilate(truth.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    precision = (found & near_truth).sum() / max(found.sum(), 1)
    assert recall > 0.7 and precision > 0.9, (recall, precision, truth.sum(), found.sum())


def test_both_conventions(untrained) -> None:
    frames, robots, _ = _trajectory(4, arm_steps=4, box_shift_at=2)
    first = change_images(frames, untrained, reference="first", robot_masks=robots)
    previous = change_images(frames, untrained, reference="previous", robot_masks=robots)
    assert not first[0].any() and not previous[0].any()
    assert first[2].any() and first[3].any()
    assert previous[2].any() and not previous[3].any()
    assert np.array_equal(first[2], previous[2])


def test_pairwise_matches_batched(untrained) -> None:
    frames, _, _ = _trajectory(5, arm_steps=4, box_shift_at=1)
    batched = change_images(frames, untrained)
    for step in range(1, 4):
        assert np.array_equal(change_image(frames[step], frames[0], untrained), batched[step])


def test_a_mild_global_shading_change_is_ignored(untrained) -> None:
    frame, _, _ = render(make_scene(np.random.default_rng(6)))
    darker = (frame.astype(np.float32) * 0.93).astype(np.uint8)
    assert change_image(darker, frame, untrained).mean() < 0.01


def test_output_size_follows_the_config(untrained) -> None:
    frames, robots, _ = _trajectory(7, arm_steps=3, box_shift_at=1)
    config = ChangeConfig(change_size=16)
    assert change_images(frames, untrained, config, robot_masks=robots).shape == (3, 16, 16)


def test_overlay_png() -> None:
    frame = np.full((128, 128, 3), 100, np.uint8)
    change = np.zeros((32, 32), bool)
    change[:8, :8] = True
    image = np.asarray(Image.open(io.BytesIO(change_overlay_png(frame, change))).convert("RGB"))
    assert image.shape == (128, 128, 3)
    assert image[:32, :32, 0].min() > 150 and image[:32, :32, 1].max() < 100
    assert np.array_equal(image[32:, 32:], frame[32:, 32:])
