"""The simulator-side truth of change and the scoring of f_c against it, on hand-built episodes."""

from __future__ import annotations

import numpy as np

from core.change.evaluation import score_change
from core.change.ground_truth import Episode, TruthConfig, changed_objects, object_changed, truth_cells


def _episode(kind: str = "expert") -> Episode:
    """Three 32x32 frames: a door (hinge) swings at frame 2; a box (free) never moves; the robot
    covers the left columns throughout and, at frame 2, the top of the door's new part."""
    steps, size = 3, 32
    frames = np.zeros((steps, size, size, 3), np.uint8)
    robot = np.zeros((steps, size, size), bool)
    robot[:, :, :4] = True
    door = np.zeros((steps, size, size), bool)
    door[:, 8:16, 8:16] = True
    door[2] = False
    door[2, 8:16, 12:20] = True
    robot[2, 8:12, 16:20] = True
    box = np.zeros((steps, size, size), bool)
    box[:, 20:28, 20:28] = True
    depth = np.ones((steps, size, size), np.float32)
    depth[2, 20:22, 20:22] = 0.5  # the box is still; its depth change must not count
    door_state = np.array([[0.0], [0.01], [0.4]], np.float32)
    box_state = np.tile(np.array([0.1, 0.2, 0.3, 1, 0, 0, 0], np.float32), (steps, 1))
    return Episode(
        kind=kind,
        kitchen="kitchen1",
        target="cabinet",
        frames=frames,
        robot_masks=robot,
        object_masks={"door": door, "box": box},
        depth=depth,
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
    # The door left columns 8..11 and now covers 16..19 (cells of 4 px); the robot hides rows 8..11 of the latter.
    expected = np.zeros((8, 8), bool)
    expected[2:4, 2] = True
    expected[3, 4] = True
    assert np.array_equal(cells[2], expected), cells[2].astype(int)
    previous = truth_cells(episode, config, reference="previous")
    assert np.array_equal(previous[2], cells[2]) and not previous[1].any()


def test_depth_motion_inside_a_changed_object_counts() -> None:
    episode = _episode()
    episode.object_masks["door"][2] = episode.object_masks["door"][0]
    episode.depth[2, 8:16, 8:16] = 0.8
    cells = truth_cells(episode, TruthConfig(change_size=8, cell_fraction=0.5))
    assert cells[2, 2:4, 2:4].all() and cells[2].sum() == 4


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
