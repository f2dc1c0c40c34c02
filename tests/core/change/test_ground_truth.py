"""The simulator-side truth of change and the scoring of f_c against it, on hand-built episodes."""

from __future__ import annotations

import numpy as np

from core.change.evaluation import score_change
from core.change.ground_truth import (
    Episode,
    TruthConfig,
    changed_objects,
    object_changed,
    truth_cells,
    truth_pixels,
)

ROBOT, DOOR, HANDLE, BOX = 1, 10, 11, 20


def _episode(kind: str = "expert") -> Episode:
    """Three 32x32 frames (geom ids; 0 is static scenery): a door (hinge) slides right at frame 2,
    its handle with it; a box (free) never moves; the robot covers the left columns throughout and,
    at frame 2, the top of the door's new part."""
    steps, size = 3, 32
    segmentation = np.zeros((steps, size, size), np.int32)
    segmentation[:, :, :4] = ROBOT
    segmentation[:2, 8:16, 8:16] = DOOR
    segmentation[:2, 12:14, 10:12] = HANDLE
    segmentation[2, 8:16, 12:20] = DOOR
    segmentation[2, 12:14, 14:16] = HANDLE
    segmentation[2, 8:12, 16:20] = ROBOT
    segmentation[:, 20:28, 20:28] = BOX
    door_state = np.array([[0.0], [0.01], [0.4]], np.float32)
    box_state = np.tile(np.array([0.1, 0.2, 0.3, 1, 0, 0, 0], np.float32), (steps, 1))
    return Episode(
        kind=kind,
        kitchen="kitchen1",
        target="cabinet",
        frames=np.zeros((steps, size, size, 3), np.uint8),
        segmentation=segmentation,
        robot_geoms=np.array([ROBOT]),
        object_geoms={"door": np.array([DOOR, HANDLE]), "box": np.array([BOX])},
        object_states={"door": door_state, "box": box_state},
        kinds={"door": "hinge", "box": "free"},
    )


def test_object_changed_tolerances() -> None:
    config = TruthConfig()
    assert not object_changed("hinge", np.array([0.01]), np.array([0.0]), config)
    assert object_changed("slide", np.array([0.05]), np.array([0.0]), config)
    pose = np.array([0, 0, 0, 1, 0, 0, 0], np.float64)
    moved = pose.copy()
    moved[0] = 0.02
    turned = pose.copy()
    turned[3:] = [np.cos(0.1), 0, 0, np.sin(0.1)]
    assert not object_changed("free", pose, pose, config)
    assert object_changed("free", moved, pose, config)
    assert object_changed("free", turned, pose, config)


def test_changed_objects_and_cells() -> None:
    episode = _episode()
    config = TruthConfig(change_size=8, cell_fraction=0.5)
    changed = changed_objects(episode, config)
    assert changed.tolist() == [[False, False], [False, False], [True, False]]
    cells = truth_cells(episode, config)
    assert not cells[:2].any()
    # The door left columns 8..11 and now covers 16..19 (cells of 4 px); the robot hides rows 8..11 of
    # the latter. Inside columns 12..15 only the handle's old and new places changed (too few pixels).
    expected = np.zeros((8, 8), bool)
    expected[2:4, 2] = True
    expected[3, 4] = True
    assert np.array_equal(cells[2], expected), cells[2].astype(int)
    previous = truth_cells(episode, config, reference="previous")
    assert np.array_equal(previous[2], cells[2]) and not previous[1].any()


def test_part_swaps_count_and_still_objects_do_not() -> None:
    episode = _episode()
    pixels = truth_pixels(episode, TruthConfig())
    assert pixels[2, 12:14, 10:12].all()  # the handle left: door face there now
    assert pixels[2, 12:14, 14:16].all()  # the handle arrived over the door face
    assert not pixels[2, 8:12, 12:16].any()  # door face in both frames
    episode.segmentation[2, 20:22, 20:22] = 0  # the box looks different, but its state did not change
    assert not truth_pixels(episode, TruthConfig())[2, 20:28, 20:28].any()


def test_score_change_figures() -> None:
    truth = np.zeros((3, 4, 4), bool)
    truth[2, 0, :2] = True
    found = truth.copy()
    found[2, 0, 1] = False
    found[2, 3, 3] = True
    robot_only_truth = np.zeros((3, 4, 4), bool)
    robot_only_found = robot_only_truth.copy()
    robot_only_found[1, 0, 0] = True
    figures = score_change([found, robot_only_found], [truth, robot_only_truth], ["expert", "robot_only"])
    assert figures["precision"] == 1 / 3
    assert figures["recall"] == 1 / 2
    assert figures["iou"] == 1 / 4
    assert figures["robot_only_false_positive_rate"] == 1 / 32
    assert figures["detection_rate"] == 1.0 and figures["detection_episodes"] == 1
    missed = score_change([found, found], [truth, truth], ["expert", "expert"], detection_cells=3)
    assert missed["detection_rate"] == 0.0
