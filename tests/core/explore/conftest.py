"""Fixtures: a small trained robot segmenter, and a migrated SQLite store under a temporary ALAN_DATA."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from core.change.checkpoints import model_path
from core.change.segmenter import SegmenterConfig, save_segmenter
from core.change.training import TrainConfig, train_segmenter
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore


@pytest.fixture(scope="session")
def kitchen():
    """One kitchen for the in-process runs (building it and its renderer costs seconds); every run
    resets it fresh with its seed. Sized like the smoke preset."""
    from core.explore import resolve
    from core.kitchen import AlanKitchenEnv

    config = resolve("smoke")
    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=config.env.image_size,
                         episode_length=config.env.episode_length, reset_mode=config.env.reset_mode)
    yield env
    env.close()


@pytest.fixture(scope="session")
def segmenter_checkpoint(tmp_path_factory, kitchen) -> Path:
    """m_phi trained briefly on ground-truth robot masks of kitchen1 at 64x64: enough for f_c to run as
    it does in the lab (these tests check the loop, not the segmenter's accuracy)."""
    torch.set_num_threads(1)
    kitchen.reset(seed=0)
    rng = np.random.default_rng(0)
    frames, masks = [], []
    for index in range(8):
        kitchen.randomize_arm(rng, near_objects=index % 2 == 0)
        frames.append(kitchen.render_camera(kitchen.policy_camera)["rgb"])
        masks.append(kitchen.robot_mask())
    config = TrainConfig(epochs=3, batch_size=4, network=SegmenterConfig(resolution=32, channels=(8, 16, 16)))
    model, _ = train_segmenter(np.stack(frames), np.stack(masks), config)
    path = tmp_path_factory.mktemp("segmenter") / "segmenter.pt"
    save_segmenter(model, path, {"purpose": "tests/core/explore"})
    return path


@pytest.fixture
def lab(tmp_path, monkeypatch, segmenter_checkpoint):
    """(store, sessions, new_run) over a fresh database; ``new_run(method, seed)`` returns a run id."""
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    monkeypatch.delenv("ALAN_DB_URL", raising=False)
    model_path(tmp_path).parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(segmenter_checkpoint, model_path(tmp_path))
    engine = make_engine()
    upgrade(engine)
    sessions = session_factory(engine)

    def new_run(method: str, seed: int = 0, target: str = "cabinet") -> int:
        with sessions() as session:
            return crud.create_run(
                session, kitchen="kitchen1", target=target, method=method, preset="smoke", seed=seed
            ).id

    yield TrajectoryStore(engine), sessions, new_run
    engine.dispose()
