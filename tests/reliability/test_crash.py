"""A lab killed mid-run loses nothing committed and resumes; a lab asked to stop checkpoints first (on SQLite and
on PostgreSQL)."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pytest
import sqlalchemy as sa
import torch

from benchmarks.live import LiveServer
from storage.db import make_engine
from storage.store import TrajectoryStore
from tests.integrity import integrity_problems

pytestmark = pytest.mark.slow

TRAJECTORIES = 7
WAIT = 240


def integrity(server: LiveServer) -> list[str]:
    engine = make_engine(server.database_url)
    try:
        return integrity_problems(engine)
    finally:
        engine.dispose()


def start_run(server: LiveServer, trajectories: int) -> dict:
    body = {"kitchen": "kitchen1", "target": "cabinet", "method": "alan", "preset": "smoke",
            "trajectories": trajectories}
    response = server.client.post("/runs", json=body)
    assert response.status_code == 201, response.text
    (run,) = response.json()
    return run


def stored(server: LiveServer, run_id: int) -> list[dict]:
    page = server.client.get("/trajectories", params={"run_id": run_id, "limit": 1000}).json()
    return page["items"]


def assert_decodable(server: LiveServer, rows: list[dict]) -> None:
    """Every trajectory row reads back whole from the database: frames, actions, change images."""
    engine = make_engine(server.database_url)
    try:
        store = TrajectoryStore(engine)
        for row in rows:
            record = store.get(row["id"])
            length = row["length"]
            assert record.frames.shape[0] == length + 1 and record.frames.dtype == np.uint8, record.frames.shape
            assert record.actions.shape[0] == length and np.isfinite(record.actions).all()
            assert record.change.shape[0] == length + 1
    finally:
        engine.dispose()


def children(pid: int) -> set[int]:
    """The processes ``pid`` started (Linux's /proc)."""
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        found.update(int(child) for child in (task / "children").read_text().split())
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def test_sigkill_loses_nothing_committed_and_the_run_resumes(tmp_path, db_url):
    server = LiveServer(tmp_path / "lab", db_url=db_url).start()
    try:
        run = start_run(server, TRAJECTORIES)
        seen = server.wait_for(lambda: rows if len(rows := stored(server, run["id"])) >= 2 else None, WAIT,
                               "two stored trajectories")
        assert server.process is not None
        # The run explores in a process of its own (ALAN_JOB_PROCESSES' default), which must not outlive its lab:
        # left running, it would go on checkpointing the run the restarted lab resumes.
        explorers = children(server.process.pid)
        assert explorers, "the exploration job runs in a child process"
        server.signal(signal.SIGKILL)
        deadline = time.monotonic() + 30
        while any(alive(pid) for pid in explorers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(alive(pid) for pid in explorers), "the exploration process outlived its lab"
        assert integrity(server) == []

        server.start()
        after = server.client.get(f"/runs/{run['id']}").json()
        assert after["status"] == "interrupted", after
        job = server.client.get(f"/jobs/{run['job_id']}").json()
        assert job["status"] == "interrupted", job
        # Every row served before the kill was committed and is still there (a kill loses at most the
        # open transaction); the run's indices are a gap-free prefix and each row decodes whole.
        rows = stored(server, run["id"])
        assert [row["index"] for row in rows] == list(range(len(rows))) and 2 <= len(rows) < TRAJECTORIES
        assert {row["id"] for row in seen} <= {row["id"] for row in rows}, "a trajectory served before the kill is gone"
        assert_decodable(server, rows)
        for t in (0, rows[-1]["length"]):
            assert server.client.get(f"/trajectories/{rows[-1]['id']}/frames/{t}.png").status_code == 200

        resumed = server.client.post(f"/runs/{run['id']}/resume")
        assert resumed.status_code == 202, resumed.text
        server.wait_for(
            lambda: server.client.get(f"/runs/{run['id']}").json()["status"] in ("finished", "failed"),
            WAIT, "the resumed run to end",
        )
        final = server.client.get(f"/runs/{run['id']}").json()
        assert final["status"] == "finished", (final, server.log()[-3000:])
        rows_after = stored(server, run["id"])
        assert [row["index"] for row in rows_after] == list(range(TRAJECTORIES))
        assert len({row["id"] for row in rows_after}) == TRAJECTORIES
        assert [row["id"] for row in rows_after[: len(rows)]] == [row["id"] for row in rows], "rows were rewritten"
        assert_decodable(server, rows_after)
    finally:
        server.stop()
    assert integrity(server) == []


def test_sigterm_stops_jobs_at_a_safe_point_with_a_checkpoint(tmp_path, db_url):
    server = LiveServer(tmp_path / "lab", db_url=db_url).start()
    try:
        run = start_run(server, TRAJECTORIES)
        server.wait_for(lambda: len(stored(server, run["id"])) >= 1, WAIT, "a stored trajectory")
        status = server.signal(signal.SIGTERM)
    finally:
        server.stop()
    # uvicorn shuts down cleanly and then re-raises the signal, so the exit reads as "killed by SIGTERM".
    assert status in (0, -signal.SIGTERM), server.log()[-3000:]
    assert "Application shutdown complete" in server.log()
    assert "did not stop within the shutdown timeout" not in server.log()
    assert integrity(server) == []

    engine = make_engine(server.database_url)
    try:
        with engine.connect() as connection:
            run_status = connection.execute(sa.text("SELECT status FROM runs WHERE id = :id"), {"id": run["id"]}).scalar()
            job_status = connection.execute(sa.text("SELECT status FROM jobs WHERE id = :id"),
                                            {"id": run["job_id"]}).scalar()
        count = TrajectoryStore(engine).count(run["id"])
    finally:
        engine.dispose()
    assert (str(run_status).lower(), str(job_status).lower()) == ("interrupted", "interrupted")
    assert 1 <= count < TRAJECTORIES
    checkpoint = torch.load(server.data_dir / "runs" / str(run["id"]) / "checkpoint.pt", weights_only=False)
    assert checkpoint["stored"] == count, "the checkpoint was written at the stop, after the last stored trajectory"
