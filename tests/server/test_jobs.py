"""The job manager: bounded workers and queueing, progress in the Job table, failures, cancel, shutdown."""

from __future__ import annotations

import threading

import pytest

from server.jobs import JOB_KINDS, JobContext, JobKind, register_job_kind
from storage import crud
from storage.models import Status
from tests.server.conftest import lab_client

from .conftest import WAIT, add_run


def job(lab, job_id):
    with lab.read_sessions() as session:
        return crud.get_job(session, job_id)


def test_a_job_records_progress_and_its_result(lab, gate):
    job_id = lab.jobs.submit(gate.name, {"x": 1})
    assert gate.started.acquire(timeout=WAIT)
    running = job(lab, job_id)
    assert running.status == Status.RUNNING and running.progress == 0.5 and running.heartbeat_at is not None
    assert running.message == "step 1/2"
    gate.release.set()
    lab.jobs.wait(job_id, timeout=WAIT)
    done = job(lab, job_id)
    assert done.status == Status.FINISHED and done.progress == 1.0
    assert done.result == {"answer": 42, "params": {"x": 1}} and done.error is None
    assert done.finished_at >= done.started_at


def test_an_exception_becomes_a_failed_job_and_the_server_lives_on(client, lab):
    def explode(context: JobContext) -> dict:
        raise ValueError("the kitchen caught fire")

    register_job_kind(JobKind(name="test-explode", function=explode, description="fails"))
    try:
        job_id = lab.jobs.submit("test-explode", {})
        lab.jobs.wait(job_id, timeout=WAIT)
    finally:
        JOB_KINDS.pop("test-explode")
    failed = job(lab, job_id)
    assert failed.status == Status.FAILED
    assert failed.error == "ValueError: the kitchen caught fire"
    assert client.get("/api/health").json()["status"] == "ok"


def test_jobs_beyond_the_worker_count_queue(lab, gate):
    ids = [lab.jobs.submit(gate.name, {"n": n}) for n in range(3)]
    assert gate.started.acquire(timeout=WAIT) and gate.started.acquire(timeout=WAIT)
    states = [job(lab, job_id).status for job_id in ids]
    assert states == [Status.RUNNING, Status.RUNNING, Status.QUEUED]
    gate.release.set()
    for job_id in ids:
        lab.jobs.wait(job_id, timeout=WAIT)
    assert [job(lab, job_id).status for job_id in ids] == [Status.FINISHED] * 3


def test_cancel_stops_a_running_job_and_a_queued_one_never_starts(lab, gate):
    ids = [lab.jobs.submit(gate.name, {}) for _ in range(3)]
    assert gate.started.acquire(timeout=WAIT) and gate.started.acquire(timeout=WAIT)
    assert lab.jobs.cancel(ids[0]) and lab.jobs.cancel(ids[2])
    lab.jobs.wait(ids[0], timeout=WAIT)
    lab.jobs.wait(ids[2], timeout=WAIT)
    assert job(lab, ids[0]).status == Status.STOPPED
    queued = job(lab, ids[2])
    assert queued.status == Status.STOPPED and queued.started_at is None
    assert not lab.jobs.cancel(ids[0]), "an ended job is no longer live"
    gate.release.set()
    lab.jobs.wait(ids[1], timeout=WAIT)
    assert job(lab, ids[1]).status == Status.FINISHED


def test_a_job_that_owns_a_run_drives_its_state(lab, run_gate):
    run, _ = add_run(lab, status="queued")
    job_id = lab.jobs.submit(run_gate.name, {}, run_id=run.id)
    assert run_gate.started.acquire(timeout=WAIT)
    with lab.read_sessions() as session:
        live = crud.get_run(session, run.id)
        assert live.status == Status.RUNNING and live.started_at is not None
    lab.jobs.cancel(job_id)
    lab.jobs.wait(job_id, timeout=WAIT)
    with lab.read_sessions() as session:
        assert crud.get_run(session, run.id).status == Status.STOPPED


def test_unknown_kinds_are_refused(lab):
    with pytest.raises(KeyError, match="unknown job kind"):
        lab.jobs.submit("no-such-kind", {})


def test_shutdown_interrupts_running_jobs(settings, run_gate):


    with lab_client(settings) as client:
        lab = client.app.state.lab
        run, _ = add_run(lab, status="queued")
        job_id = lab.jobs.submit(run_gate.name, {}, run_id=run.id)
        assert run_gate.started.acquire(timeout=WAIT)
    with lab_client(settings) as client:
        lab = client.app.state.lab
        ended = job(lab, job_id)
        assert ended.status == Status.INTERRUPTED and ended.finished_at is not None
        with lab.read_sessions() as session:
            assert crud.get_run(session, run.id).status == Status.INTERRUPTED


def test_running_jobs_keep_a_heartbeat(lab, gate):
    job_id = lab.jobs.submit(gate.name, {})
    assert gate.started.acquire(timeout=WAIT)
    first = job(lab, job_id).heartbeat_at
    beats = threading.Event()
    # The gate job reports nothing while it waits, so only the manager's heartbeat can move the stamp.
    for _ in range(WAIT * 20):
        if job(lab, job_id).heartbeat_at > first:
            beats.set()
            break
        beats.wait(0.05)
    assert beats.is_set(), "the heartbeat never moved"
    gate.release.set()
    lab.jobs.wait(job_id, timeout=WAIT)


def test_start_marks_jobs_a_dead_server_left_live_as_interrupted(settings):


    with lab_client(settings) as client:
        lab = client.app.state.lab
        run, _ = add_run(lab, status="running")
        with lab.sessions() as session:
            # What a killed process leaves behind: rows that say live, with no thread behind them.
            running = crud.create_job(session, "explore", {}, run_id=run.id)
            crud.update_job(session, running.id, status=Status.RUNNING)
            queued = crud.create_job(session, "segmenter", {})
    with lab_client(settings) as client:
        lab = client.app.state.lab
        assert job(lab, running.id).status == Status.INTERRUPTED
        assert job(lab, queued.id).status == Status.INTERRUPTED
        with lab.read_sessions() as session:
            assert crud.get_run(session, run.id).status == Status.INTERRUPTED
        assert client.get("/api/health").json()["live_jobs"] == 0
