"""Retrieval by Eq. (gc-policy): exact ranking on known embeddings and on perturbed goal frames."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.goals.contrastive import TimeContrastiveConfig, TimeContrastiveEncoder, train_encoder
from core.goals.features import PixelFeatures
from core.goals.knn import rank_trajectories, retrieve
from tests.core.goals.synthetic import perturb, synthetic_trajectories


def test_rank_takes_the_minimum_over_each_trajectory_then_the_argmin():
    goal = np.zeros(2, dtype=np.float32)
    embeddings = [
        np.array([[5.0, 0.0], [3.0, 0.0], [4.0, 0.0]]),  # nearest frame at distance 3 (step 1)
        np.array([[9.0, 9.0], [0.0, 1.0]]),  # nearest frame at distance 1 (step 1)
        np.array([[0.0, 2.0], [2.0, 0.5], [0.6, 0.8], [7.0, 0.0]]),  # distance 1 at step 2 (0.6, 0.8)
    ]
    ranked = rank_trajectories(goal, embeddings)
    assert [match.trajectory for match in ranked] == [1, 2, 0]
    assert [match.step for match in ranked] == [1, 2, 1]
    assert ranked[0].distance == pytest.approx(1.0)
    assert ranked[1].distance == pytest.approx(1.0)
    assert ranked[2].distance == pytest.approx(3.0)


def test_rank_rejects_mismatched_feature_widths():
    with pytest.raises(AssertionError):
        rank_trajectories(np.zeros(3), [np.zeros((4, 2))])
    with pytest.raises(AssertionError):  # one goal per trajectory, or one for all
        rank_trajectories(np.zeros((3, 2)), [np.zeros((4, 2))] * 2)


def test_rank_with_one_goal_per_trajectory_measures_each_against_its_own():
    embeddings = [np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 1.0]])]
    # Against one goal (1, 0) the first trajectory reaches it; with a goal of its own each does, the second exactly
    assert [match.trajectory for match in rank_trajectories(np.array([1.0, 0.0]), embeddings)] == [0, 1]
    ranked = rank_trajectories(np.array([[3.0, 0.0], [0.0, 1.0]]), embeddings)
    assert [(match.trajectory, match.step) for match in ranked] == [(1, 1), (0, 1)]
    assert [match.distance for match in ranked] == pytest.approx([0.0, 2.0])


@pytest.mark.parametrize(("known", "step"), [(3, 7), (5, 12), (0, 2)])
def test_a_perturbed_frame_retrieves_its_own_trajectory_first_with_pixels(known, step):
    trajectories = synthetic_trajectories(8, 12, seed=1)
    goal = perturb(trajectories[known][step], seed=step)
    ranked = retrieve(goal, trajectories, PixelFeatures())
    assert ranked[0].trajectory == known
    assert abs(ranked[0].step - step) <= 1
    assert ranked[0].distance < ranked[1].distance


def test_a_perturbed_frame_retrieves_its_own_trajectory_first_with_the_trained_encoder():
    torch.manual_seed(0)
    trajectories = synthetic_trajectories(8, 12, seed=2)
    config = TimeContrastiveConfig(image_size=48, channels=(16, 32, 32), embed_dim=32, steps=150, batch=16,
                                   learning_rate=1e-3)
    encoder = TimeContrastiveEncoder(config)
    train_encoder(encoder, trajectories)
    hits = 0
    queries = [(1, 9), (4, 11), (6, 10), (2, 3), (7, 6)]
    for known, step in queries:
        ranked = retrieve(perturb(trajectories[known][step], seed=known), trajectories, encoder, top=3)
        assert len(ranked) == 3
        hits += int(ranked[0].trajectory == known)
    assert hits >= 4, f"the time-contrastive features found the goal's trajectory {hits} of {len(queries)} times"
