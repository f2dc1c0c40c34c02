"""Runs: create, list with filters, update the life cycle, interrupt on start, delete with cascade."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from storage import crud
from storage.models import Frame, Label, Metric, Status, Trajectory
from tests.storage.factories import make_trajectory


def test_create_and_get(session, sessions):
    run = crud.create_run(
        session,
        kitchen="kitchen2",
        target="pot",
        method="ec",
        preset="small",
        seed=7,
        config={"lr": 3e-4},
        name="a",
    )
    with sessions() as other:
        loaded = crud.get_run(other, run.id)
        assert (loaded.kitchen, loaded.target, loaded.method, loaded.preset, loaded.seed) == (
            "kitchen2",
            "pot",
            "ec",
            "small",
            7,
        )
        assert loaded.config == {"lr": 3e-4} and loaded.name == "a"
        assert loaded.status == Status.QUEUED and loaded.progress == 0.0
        assert loaded.created_at.tzinfo is not None and loaded.started_at is None
    assert crud.get_run(session, 999) is None


def test_list_filters_newest_first(session):
    ids = [
        crud.create_run(session, kitchen=k, target=t, method=m, preset="smoke").id
        for k, t, m in [("kitchen1", "knife", "alan"), ("kitchen1", "pan", "ec"), ("kitchen2", "pot", "alan")]
    ]
    assert [r.id for r in crud.list_runs(session)] == ids[::-1]
    assert [r.id for r in crud.list_runs(session, method="alan")] == [ids[2], ids[0]]
    assert [r.id for r in crud.list_runs(session, kitchen="kitchen1", target="pan")] == [ids[1]]
    assert [r.id for r in crud.list_runs(session, offset=1, limit=1)] == [ids[1]]
    crud.update_run(session, ids[0], status=Status.RUNNING)
    assert [r.id for r in crud.list_runs(session, status=Status.RUNNING)] == [ids[0]]


def test_update_stamps_times(session, run):
    running = crud.update_run(session, run.id, status="running", progress=0.25)
    assert running.status == Status.RUNNING and running.started_at is not None and running.finished_at is None
    started = running.started_at
    failed = crud.update_run(session, run.id, status=Status.FAILED, error="boom")
    assert failed.finished_at >= started and failed.error == "boom" and failed.progress == 0.25
    assert crud.update_run(session, run.id, status=Status.RUNNING).started_at == started
    with pytest.raises(ValueError, match="seed"):
        crud.update_run(session, run.id, seed=1)
    with pytest.raises(KeyError):
        crud.update_run(session, 999, progress=1.0)


def test_interrupt_running_runs(session, run):
    other = crud.create_run(session, kitchen="kitchen1", target="pan", method="ec", preset="smoke")
    crud.update_run(session, run.id, status=Status.RUNNING)
    assert crud.interrupt_running_runs(session) == 1
    session.expire_all()
    assert crud.get_run(session, run.id).status == Status.INTERRUPTED
    assert crud.get_run(session, other.id).status == Status.QUEUED


def test_delete_cascades(session, store, run, rng):
    trajectory_id = store.append(run.id, 0, make_trajectory(rng))
    crud.set_label(session, trajectory_id, "ada", True)
    crud.log_metrics(session, run.id, 1, {"loss/model": 1.0})
    assert crud.delete_run(session, run.id)
    assert not crud.delete_run(session, run.id)
    for table in (Trajectory, Frame, Label, Metric):
        assert session.scalar(sa.select(sa.func.count()).select_from(table)) == 0, table
