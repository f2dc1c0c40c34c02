"""Goal retrieval, exactly Eq. (gc-policy): tau* = argmin_i min_{x_j in tau_i} ||phi(x_g) - phi(x_j)||_2."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core.goals.extractor import FeatureExtractor


@dataclass(frozen=True)
class Match:
    """One trajectory's nearest frame to the goal: its position in the searched list, the step j of
    that frame (x_j, so the actions a_0 .. a_{j-1} lead to it) and ||phi(x_g) - phi(x_j)||_2."""

    trajectory: int
    step: int
    distance: float


def rank_trajectories(goal: np.ndarray, embeddings: Sequence[np.ndarray]) -> list[Match]:
    """Rank trajectories by their nearest frame to the goal.

    ``goal`` is phi(x_g), shape (D,), or one phi(x_g) per trajectory, shape (N, D) (a relative phi that measures
    the goal against each trajectory's own start); ``embeddings[i]`` is phi of every frame of trajectory i,
    shape (T_i + 1, D). Returns one Match per trajectory, nearest first (ties keep list order).
    """
    assert goal.ndim == 1 or (goal.ndim == 2 and len(goal) == len(embeddings)), (goal.shape, len(embeddings))
    matches = []
    for index, frames in enumerate(embeddings):
        target = goal if goal.ndim == 1 else goal[index]
        assert frames.ndim == 2 and frames.shape[1] == target.shape[0], (index, frames.shape, goal.shape)
        distances = np.linalg.norm(frames.astype(np.float64) - target.astype(np.float64), axis=1)
        step = int(np.argmin(distances))
        matches.append(Match(trajectory=index, step=step, distance=float(distances[step])))
    return sorted(matches, key=lambda match: match.distance)


def retrieve(goal_image: np.ndarray, trajectories: Sequence[np.ndarray], extractor: FeatureExtractor,
             top: int | None = None) -> list[Match]:
    """Embed the goal image (H, W, 3) and every frame of each trajectory ((T_i+1, H, W, 3) uint8) with
    ``extractor`` and rank; the first ``top`` matches (all when None)."""
    assert goal_image.ndim == 3 and goal_image.dtype == np.uint8, (goal_image.shape, goal_image.dtype)
    goal = extractor.embed(goal_image[None])[0]
    ranked = rank_trajectories(goal, [extractor.embed(frames) for frames in trajectories])
    return ranked if top is None else ranked[:top]
