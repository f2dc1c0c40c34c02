"""Fixtures of the browser tests: skip cleanly where Chromium is not installed; a small robot segmenter."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from tests.web.live import CHROMIUM


@pytest.fixture(autouse=True)
def _needs_chromium(request) -> None:
    if request.node.get_closest_marker("browser") and not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is not installed (.ci/run installs it)")


@pytest.fixture(scope="session")
def segmenter_checkpoint(tmp_path_factory) -> Path:
    """A robot segmenter m_phi trained briefly on kitchen1's ground-truth masks at the smoke image size,
    so a smoke run starts exploring at once (these tests check the UI, not the segmenter's accuracy)."""
    import torch

    from core.change.segmenter import SegmenterConfig, save_segmenter
    from core.change.training import TrainConfig, train_segmenter
    from core.explore import resolve
    from core.kitchen import AlanKitchenEnv

    torch.set_num_threads(1)
    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=resolve("smoke").env.image_size)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    frames, masks = [], []
    for index in range(12):
        env.randomize_arm(rng, near_objects=index % 2 == 0)
        frames.append(env.render_camera(env.policy_camera)["rgb"])
        masks.append(env.robot_mask())
    env.close()
    config = TrainConfig(epochs=4, batch_size=4, network=SegmenterConfig(resolution=32, channels=(8, 16, 16)))
    model, _ = train_segmenter(np.stack(frames), np.stack(masks), config)
    path = tmp_path_factory.mktemp("segmenter") / "segmenter.pt"
    save_segmenter(model, path, {"purpose": "tests/web"})
    return path


@pytest.fixture
def explorable_data(tmp_path, segmenter_checkpoint) -> Path:
    """A fresh data directory that already holds a robot segmenter."""
    import shutil

    from core.change.checkpoints import model_path

    data = tmp_path / "data"
    target = model_path(data)
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(segmenter_checkpoint, target)
    return data
