"""Scoring f_c against the simulator's truth: precision, recall, IoU, robot-only false positives, detection."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from core.change.ground_truth import Episode, TruthConfig, changed_objects, truth_cells
from core.change.metric import ChangeConfig, Reference, change_from_parts
from core.change.segmenter import RobotSegmenter
from core.change.training import mask_iou


def score_change(
    predicted: Sequence[np.ndarray],
    truth: Sequence[np.ndarray],
    kinds: Sequence[str],
    detection_cells: int = 1,
) -> dict[str, float | int | None]:
    """Figures of predicted against true change images, one (T+1, C, C) bool pair per episode.

    Frame 0 is left out (it is empty by construction). precision / recall / iou pool the cells of
    all frames of all episodes; robot_only_false_positive_rate is the mean share of cells set on
    robot-only episodes (where nothing may be set); detection_rate is the share of episodes whose
    last frame truly changed whose prediction sets at least ``detection_cells`` cells there. A rate
    without episodes to measure it on is None.
    """
    assert len(predicted) == len(truth) == len(kinds), (len(predicted), len(truth), len(kinds))
    hits = false_alarms = misses = 0
    robot_only_rates, detections = [], []
    for found, true, kind in zip(predicted, truth, kinds, strict=True):
        assert found.shape == true.shape and found.dtype == bool, (found.shape, true.shape, found.dtype)
        found, true = found[1:], true[1:]
        hits += int((found & true).sum())
        false_alarms += int((found & ~true).sum())
        misses += int((~found & true).sum())
        if kind == "robot_only":
            robot_only_rates.append(float((found & ~true).mean()))
        if true[-1].any():
            detections.append(bool(found[-1].sum() >= detection_cells))
    return {
        "precision": hits / max(hits + false_alarms, 1),
        "recall": hits / max(hits + misses, 1),
        "iou": hits / max(hits + false_alarms + misses, 1),
        "robot_only_false_positive_rate": float(np.mean(robot_only_rates)) if robot_only_rates else None,
        "detection_rate": float(np.mean(detections)) if detections else None,
        "detection_episodes": len(detections),
        "robot_only_episodes": len(robot_only_rates),
    }


def evaluate_change(
    episodes: Sequence[Episode],
    segmenter: RobotSegmenter,
    change: ChangeConfig = ChangeConfig(),
    truth: TruthConfig = TruthConfig(),
    detection_cells: int = 1,
) -> dict[str, Any]:
    """Every figure of ``alan change eval``: for the learned and the ground-truth robot mask, under
    both conventions, the ``score_change`` figures; the segmenter's IoU on the episodes' frames; the
    cost per frame of f_c (segmenter pass included; wall clock and this process's CPU time, which a
    busy machine inflates less); and how the episodes break down."""
    assert (change.change_size, change.cell_fraction) == (truth.change_size, truth.cell_fraction), (change, truth)
    kinds = [episode.kind for episode in episodes]
    predicted_masks, features, seconds, cpu_seconds = [], [], 0.0, 0.0
    for episode in episodes:
        started, cpu_started = time.perf_counter(), time.process_time()
        masks, maps = segmenter.predict_with_features(episode.frames)
        change_from_parts(episode.frames, masks, maps, change, "first")
        seconds += time.perf_counter() - started
        cpu_seconds += time.process_time() - cpu_started
        predicted_masks.append(masks)
        features.append(maps)
    frames = sum(len(episode.frames) for episode in episodes)
    figures: dict[str, Any] = {
        "episodes": {
            "expert": kinds.count("expert"),
            "robot_only": kinds.count("robot_only"),
            "frames": frames,
            "expert_moved_objects": sum(
                bool(changed_objects(episode, truth)[-1].any()) for episode in episodes if episode.kind == "expert"
            ),
        },
        "segmenter": mask_iou(
            np.concatenate(predicted_masks), np.concatenate([episode.robot_masks for episode in episodes])
        ),
        "ms_per_frame": 1000.0 * seconds / max(frames, 1),
        "cpu_ms_per_frame": 1000.0 * cpu_seconds / max(frames, 1),
    }
    mask_sets: tuple[tuple[str, Sequence[np.ndarray]], ...] = (
        ("learned_mask", predicted_masks), ("true_mask", [e.robot_masks for e in episodes]))
    for reference in ("first", "previous"):
        reference_name: Reference = reference
        true_cells = [truth_cells(episode, truth, reference_name) for episode in episodes]
        for mask_name, mask_set in mask_sets:
            found = [
                change_from_parts(episode.frames, mask, maps, change, reference_name)
                for episode, mask, maps in zip(episodes, mask_set, features, strict=True)
            ]
            figures[f"{reference}/{mask_name}"] = score_change(found, true_cells, kinds, detection_cells)
    return figures
