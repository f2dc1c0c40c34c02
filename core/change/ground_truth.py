"""The simulator's truth about change: pixels of objects whose state changed, outside the robot."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from core.change.metric import Reference, reference_indices, to_cells

EpisodeKind = Literal["expert", "robot_only"]


@dataclass(frozen=True)
class TruthConfig:
    """When the simulator calls an object changed, and which of its pixels count.

    An object changed between two frames when its joint moved more than ``joint_tolerance``
    (radians for hinges, metres for slides) or its body moved more than ``position_tolerance``
    metres or turned more than ``rotation_tolerance`` radians. Its changed pixels are those that
    show a different geom in the two frames where one of the two belongs to it: where it left,
    where it arrived, and where one of its parts took another's place (a handle sliding over a
    panel). A uniformly coloured face moving within its own outline shows nothing and is not
    counted. Robot pixels of either frame are removed.
    A cell of the (change_size)^2 truth is set where ``cell_fraction`` of its pixels changed, the
    same rule as f_c's.
    """

    joint_tolerance: float = 0.02
    position_tolerance: float = 0.005
    rotation_tolerance: float = 0.05
    change_size: int = 32
    cell_fraction: float = 0.25


@dataclass
class Episode:
    """A rendered trajectory with everything needed to judge f_c on it.

    frames (T+1, H, W, 3) uint8 from the policy camera; segmentation (T+1, H, W) int32 geom ids
    (-1 where none) of the same renders; robot_geoms the robot's geom ids; object_geoms
    {label: geom ids}; object_states {label: (T+1, D) float32} in the kitchen's layout and kinds
    {label: "hinge" | "slide" | "free"} (see ``core.kitchen.layout.ObjectLayout``).
    """

    kind: EpisodeKind
    kitchen: str
    target: str
    frames: np.ndarray
    segmentation: np.ndarray
    robot_geoms: np.ndarray
    object_geoms: dict[str, np.ndarray]
    object_states: dict[str, np.ndarray]
    kinds: dict[str, str]

    def __post_init__(self) -> None:
        steps = len(self.frames)
        assert self.frames.ndim == 4 and self.frames.dtype == np.uint8, self.frames.shape
        assert self.segmentation.shape == self.frames.shape[:3], (self.segmentation.shape, self.frames.shape)
        for label, states in self.object_states.items():
            assert len(states) == steps, (label, states.shape, steps)
            assert label in self.object_geoms and label in self.kinds, label

    @property
    def robot_masks(self) -> np.ndarray:
        """(T+1, H, W) bool: the simulator's robot mask of every frame."""
        return np.isin(self.segmentation, self.robot_geoms)


def _angle_between(first: np.ndarray, second: np.ndarray) -> float:
    """Rotation angle (radians) between two unit quaternions."""
    dot = abs(float(np.dot(first, second)))
    return 2.0 * float(np.arccos(min(dot, 1.0)))


def object_changed(kind: str, state: np.ndarray, reference: np.ndarray, config: TruthConfig) -> bool:
    """Whether one object's state differs from its reference state beyond the tolerances."""
    if kind in ("hinge", "slide"):
        return bool(np.abs(state - reference).max() > config.joint_tolerance)
    assert state.shape == (7,), (kind, state.shape)
    moved = np.linalg.norm(state[:3] - reference[:3]) > config.position_tolerance
    return bool(moved or _angle_between(state[3:], reference[3:]) > config.rotation_tolerance)


def changed_objects(episode: Episode, config: TruthConfig, reference: Reference = "first") -> np.ndarray:
    """(T+1, K) bool: which objects (in ``episode.object_states`` order) changed against the reference."""
    count = len(episode.frames)
    references = reference_indices(count, reference)
    labels = list(episode.object_states)
    changed = np.zeros((count, len(labels)), dtype=bool)
    for column, label in enumerate(labels):
        states = episode.object_states[label]
        for index in range(count):
            changed[index, column] = object_changed(
                episode.kinds[label], states[index], states[references[index]], config
            )
    return changed


def truth_pixels(episode: Episode, config: TruthConfig, reference: Reference = "first") -> np.ndarray:
    """(T+1, H, W) bool: pixels where a changed object left, arrived or changed parts, outside the
    robot in both frames."""
    references = reference_indices(len(episode.frames), reference)
    changed = changed_objects(episode, config, reference)
    segmentation = episode.segmentation
    different = segmentation != segmentation[references]
    truth = np.zeros(segmentation.shape, dtype=bool)
    for column, label in enumerate(episode.object_states):
        mask = np.isin(segmentation, episode.object_geoms[label])
        truth |= different & (mask | mask[references]) & changed[:, column, None, None]
    robot = episode.robot_masks
    return truth & ~robot & ~robot[references]


def truth_cells(episode: Episode, config: TruthConfig, reference: Reference = "first") -> np.ndarray:
    """(T+1, C, C) bool: the ground-truth change image the learned f_c is scored against."""
    return to_cells(truth_pixels(episode, config, reference), config.change_size, config.cell_fraction)
