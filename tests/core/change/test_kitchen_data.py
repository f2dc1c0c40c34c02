"""Segmenter data and validation episodes rendered from the real kitchens (tiny sizes)."""

from __future__ import annotations

import numpy as np

from core.change.dataset import DatasetConfig, load_split
from core.change.episodes import EpisodeConfig, load_episodes
from core.change.ground_truth import TruthConfig, changed_objects, truth_cells


def test_split_renders_both_kitchens_and_cameras_and_caches(tmp_path) -> None:
    config = DatasetConfig(val_configurations=1)
    data = load_split(config, "val", tmp_path)
    assert data.frames.shape == (4, 128, 128, 3) and data.masks.shape == (4, 128, 128)
    assert sorted(set(data.kitchens.tolist())) == ["kitchen1", "kitchen2"]
    assert len(set(data.cameras.tolist())) == 2
    share = data.masks.mean(axis=(1, 2))
    assert (share > 0.005).all() and (share < 0.6).all(), share
    assert len(list(tmp_path.glob("segmenter-val-*.npz"))) == 1
    cached = load_split(config, "val", tmp_path)
    assert np.array_equal(cached.frames, data.frames) and np.array_equal(cached.masks, data.masks)
    other_seed = load_split(DatasetConfig(val_configurations=1, val_seed=99), "val", tmp_path)
    assert not np.array_equal(other_seed.masks, data.masks)


def test_episodes_truth(tmp_path) -> None:
    config = EpisodeConfig(settings=(("kitchen2", "shelf"),), steps=8, seed=11)
    episodes = load_episodes(config, tmp_path)
    assert [episode.kind for episode in episodes] == ["expert", "robot_only"]
    expert, robot_only = episodes
    assert expert.frames.shape == (9, 128, 128, 3)
    truth = TruthConfig()
    assert changed_objects(expert, truth)[-1].tolist() == [True, False, False]
    assert truth_cells(expert, truth)[-1].sum() >= 10
    assert not changed_objects(robot_only, truth).any()
    assert not truth_cells(robot_only, truth).any()
    assert robot_only.robot_masks[1:].any(axis=(1, 2)).all()
    assert len(list(tmp_path.glob("change-episodes-*.pkl"))) == 1
