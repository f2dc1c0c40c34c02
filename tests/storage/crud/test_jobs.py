"""Jobs: create, progress and heartbeats, finish, list, interrupt what a crash left live."""

from __future__ import annotations

import pytest

from storage import crud
from storage.models import Status


def test_life_cycle(session, run):
    job = crud.create_job(session, "explore", params={"trajectories": 5}, run_id=run.id)
    assert (job.status, job.progress, job.heartbeat_at) == (Status.QUEUED, 0.0, None)
    crud.update_job(session, job.id, status=Status.RUNNING, message="trajectory 1/5", progress=0.2)
    assert job.started_at is not None and job.heartbeat_at is not None
    beat = job.heartbeat_at
    crud.heartbeat(session, [job.id])
    session.refresh(job)
    assert job.heartbeat_at >= beat
    done = crud.update_job(session, job.id, status=Status.FINISHED, progress=1.0, result={"successes": 2})
    assert done.finished_at is not None and done.result == {"successes": 2}
    failed = crud.create_job(session, "reach")
    crud.update_job(session, failed.id, status=Status.FAILED, error="Traceback ...")
    assert crud.get_job(session, failed.id).error == "Traceback ..."
    with pytest.raises(AssertionError):
        crud.update_job(session, job.id, progress=1.5)
    with pytest.raises(KeyError):
        crud.update_job(session, 999, progress=0.5)


def test_list_filters(session, run):
    explore = crud.create_job(session, "explore", run_id=run.id)
    train = crud.create_job(session, "segmenter")
    crud.update_job(session, train.id, status=Status.RUNNING)
    assert [j.id for j in crud.list_jobs(session)] == [train.id, explore.id]
    assert [j.id for j in crud.list_jobs(session, status=Status.RUNNING)] == [train.id]
    assert [j.id for j in crud.list_jobs(session, kind="explore", run_id=run.id)] == [explore.id]


def test_interrupt_live_jobs_on_start(session, run):
    queued = crud.create_job(session, "explore", run_id=run.id)
    running = crud.create_job(session, "segmenter")
    finished = crud.create_job(session, "reach")
    crud.update_job(session, running.id, status=Status.RUNNING)
    crud.update_job(session, finished.id, status=Status.FINISHED)
    crud.update_run(session, run.id, status=Status.RUNNING)
    assert sorted(crud.interrupt_live_jobs(session)) == [queued.id, running.id]
    session.expire_all()
    statuses = [crud.get_job(session, j.id).status for j in (queued, running, finished)]
    assert statuses == [Status.INTERRUPTED, Status.INTERRUPTED, Status.FINISHED]
    assert crud.get_run(session, run.id).status == Status.INTERRUPTED
