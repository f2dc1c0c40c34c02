"""Fixtures: one kitchen for the in-process runs, and a migrated SQLite store (with the tests' tiny
segmenter) in a temporary data directory (the test's ``tmp_path``)."""

from __future__ import annotations

import pytest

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


@pytest.fixture
def lab(tmp_path, monkeypatch, install_segmenter):
    """(store, sessions, new_run) over a fresh database in ``tmp_path``, the runs' data directory;
    ``new_run(method, seed)`` returns a run id."""
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    install_segmenter(tmp_path)
    engine = make_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    upgrade(engine)
    sessions = session_factory(engine)

    def new_run(method: str, seed: int = 0, target: str = "cabinet") -> int:
        with sessions() as session:
            return crud.create_run(
                session, kitchen="kitchen1", target=target, method=method, preset="smoke", seed=seed
            ).id

    yield TrajectoryStore(engine), sessions, new_run
    engine.dispose()
