"""Fixtures for the change tests: one thread, a tiny segmenter trained on synthetic scenes."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np
import pytest
import torch

from core.change.segmenter import RobotSegmenter, SegmenterConfig
from core.change.training import TrainConfig, train_segmenter
from tests.core.change.synthetic import segmentation_set

TINY = SegmenterConfig(resolution=64, channels=(8, 16, 32))


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def synthetic_split() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {"train": segmentation_set(160, seed=0), "val": segmentation_set(40, seed=1)}


@pytest.fixture(scope="session")
def tiny_trained(synthetic_split) -> tuple[RobotSegmenter, list[dict[str, float]]]:
    frames, masks = synthetic_split["train"]
    config = TrainConfig(network=TINY, epochs=5, batch_size=16, learning_rate=1e-2)
    return train_segmenter(frames, masks, config, validation=synthetic_split["val"])


@pytest.fixture(scope="session")
def untrained() -> RobotSegmenter:
    torch.manual_seed(0)
    return RobotSegmenter(TINY).eval()
