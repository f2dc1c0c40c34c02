"""Fixtures: a lab app over its own temporary database per test, its first operator's token, test data."""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

# Offscreen MuJoCo rendering (what `make test` exports too), set before anything imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
from fastapi.testclient import TestClient

from core.types import Trajectory
from server.app import create_app
from server.jobs import JOB_KINDS, JobContext, JobKind, register_job_kind
from server.lab import Lab
from server.settings import Settings
from storage import crud
from storage.models import Run


@pytest.fixture
def settings(tmp_path) -> Settings:
    return Settings(data_dir=tmp_path, viser_enabled=False, workers=2, heartbeat_seconds=0.2, keepalive_seconds=0.5)


@pytest.fixture
def cli_settings(settings, monkeypatch) -> Settings:
    """``settings`` put in the environment too, where the ``alan`` commands run in-process read them."""
    monkeypatch.setenv("ALAN_DATA", str(settings.data_dir))
    return settings


@pytest.fixture
def explorable(settings, install_segmenter) -> Settings:
    """Settings whose data directory already holds a robot segmenter, so exploration starts at once."""
    install_segmenter(settings.data_dir)
    return settings


@contextmanager
def lab_client(settings: Settings, **options: Any) -> Iterator[TestClient]:
    """A running app over ``settings`` whose requests carry its first operator's token (reads need one too)."""
    with TestClient(create_app(settings), **options) as client:
        client.headers["Authorization"] = f"Bearer {settings.token_path.read_text().strip()}"
        yield client


@pytest.fixture
def client(settings) -> TestClient:
    """The app with the first operator's token on every request; ``anonymous`` has none."""
    with lab_client(settings) as client:
        yield client


@pytest.fixture
def anonymous(client) -> TestClient:
    """The same running app, without credentials."""
    return TestClient(client.app)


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


WAIT = 60


def read_events(client, auth, job_id: int, until=None) -> list[tuple[str, dict]]:
    """(event kind, data) of the job's event stream, read until the server closes it (the job ended)
    or until ``until(kind, data)`` holds for an event."""
    events, kind = [], None
    with client.stream("GET", f"/api/jobs/events?job_id={job_id}", headers=auth) as response:
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/event-stream")
        for line in response.iter_lines():
            if line.startswith("event:"):
                kind = line.split(":", 1)[1].strip()
            elif line.startswith("data:"):
                events.append((kind, json.loads(line.split(":", 1)[1])))
                if until is not None and until(*events[-1]):
                    break
    return events


class Gate:
    """A job kind whose jobs report progress and then wait at a safe point until released or stopped."""

    def __init__(self, name: str, owns_run: bool = False) -> None:
        self.name = name
        self.release = threading.Event()
        self.started = threading.Semaphore(0)
        self.kind = JobKind(name=name, function=self.run, description="test gate", owns_run=owns_run)

    def run(self, context: JobContext) -> dict:
        context.progress({"kind": "step", "done": 1, "total": 2})
        self.started.release()
        while not self.release.wait(0.01):
            context.check_stop()
        context.progress({"kind": "step", "done": 2, "total": 2})
        return {"answer": 42, "params": context.params}


@pytest.fixture
def gate():
    gate = Gate("test-gate")
    register_job_kind(gate.kind)
    yield gate
    gate.release.set()
    JOB_KINDS.pop(gate.name, None)


@pytest.fixture
def run_gate():
    gate = Gate("test-run-gate", owns_run=True)
    register_job_kind(gate.kind)
    yield gate
    gate.release.set()
    JOB_KINDS.pop(gate.name, None)
