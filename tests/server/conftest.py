"""Fixtures: a lab app over its own temporary database per test, its first operator's token, test data."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.types import Trajectory
from server.app import create_app
from server.lab import Lab
from server.settings import Settings
from storage import crud
from storage.models import Run


@pytest.fixture
def settings(tmp_path, monkeypatch) -> Settings:
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    monkeypatch.delenv("ALAN_DB_URL", raising=False)
    return Settings(data_dir=tmp_path, viser_enabled=False, workers=2, heartbeat_seconds=0.2, keepalive_seconds=0.5)


@pytest.fixture
def client(settings) -> TestClient:
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.fixture
def lab(client) -> Lab:
    return client.app.state.lab


@pytest.fixture
def token(client, settings) -> str:
    return settings.token_path.read_text().strip()


@pytest.fixture
def auth(token) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def make_trajectory(rng: np.random.Generator, steps: int = 4, size: int = 16, success: bool = False) -> Trajectory:
    """A small synthetic trajectory (random frames, sparse change images with change[0] empty)."""
    change = rng.random((steps + 1, 8, 8)) < 0.2
    change[0] = False
    return Trajectory(
        frames=rng.integers(0, 256, (steps + 1, size, size, 3), dtype=np.uint8),
        actions=rng.uniform(-1, 1, (steps, 7)).astype(np.float32),
        proprio=rng.normal(size=(steps + 1, 9)).astype(np.float32),
        change=change,
        change_sum=change.sum(axis=(1, 2)).astype(np.float32),
        object_state=rng.normal(size=(steps + 1, 3)).astype(np.float32),
        events={"success": success, "event": "opened" if success else None},
        predicted_reward=rng.normal(size=steps).astype(np.float32),
    )


def add_run(
    lab: Lab, method: str = "alan", successes: tuple[bool, ...] = (), target: str = "cabinet", status: str = "finished"
) -> tuple[Run, list[int]]:
    """A run with stored trajectories whose oracle verdicts are ``successes``; returns it and their ids."""
    rng = np.random.default_rng(len(successes))
    with lab.sessions() as session:
        run = crud.create_run(
            session, kitchen="kitchen1", target=target, method=method, preset="smoke", seed=0,
            config={"schedule": {"random_trajectories": 1, "explore_trajectories": max(len(successes) - 1, 0)}},
        )
        run = crud.update_run(session, run.id, status=status)
    ids = [lab.store.append(run.id, index, make_trajectory(rng, success=s)) for index, s in enumerate(successes)]
    return run, ids
