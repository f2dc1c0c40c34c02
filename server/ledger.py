"""The job manager's record keeping: job (and owned run) state in the Job and Run tables."""

from __future__ import annotations

from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Session, sessionmaker

from storage.models import Job, Run, Status, utcnow

LIVE = (Status.QUEUED, Status.RUNNING)


class JobLedger:
    """Short write transactions on the Job table, one per state change, callable from any thread.

    When ``run_state`` is given the job's run moves to that state in the same transaction, so a run
    and the job that owns it never disagree.
    """

    def __init__(self, sessions: sessionmaker[Session]) -> None:
        self._sessions = sessions

    def create(self, kind: str, params: dict[str, Any], run_id: int | None, run_state: Status | None,
               operator: str | None = None) -> int:
        with self._sessions.begin() as session:
            job = Job(kind=kind, params=params, run_id=run_id, status=Status.QUEUED, message="queued", operator=operator)
            session.add(job)
            if run_state is not None and run_id is not None:
                _set_run(session, run_id, run_state)
            session.flush()
            return job.id

    def mark_running(self, job_id: int, run_state: Status | None) -> None:
        with self._sessions.begin() as session:
            job = session.get_one(Job, job_id)
            now = utcnow()
            job.status, job.started_at, job.heartbeat_at, job.message = Status.RUNNING, now, now, "running"
            if run_state is not None and job.run_id is not None:
                run = _set_run(session, job.run_id, run_state)
                run.started_at = run.started_at or now

    def progress(self, job_id: int, fraction: float | None, event: dict[str, Any], owns_run: bool) -> None:
        """Record a progress event (and a heartbeat); the run a job owns shares its fraction done."""
        with self._sessions.begin() as session:
            job = session.get_one(Job, job_id)
            job.heartbeat_at = utcnow()
            job.message = _describe(event)[:256]
            if fraction is not None:
                job.progress = fraction
                if owns_run and job.run_id is not None:
                    session.get_one(Run, job.run_id).progress = fraction

    def heartbeat(self, job_ids: list[int]) -> None:
        if not job_ids:
            return
        with self._sessions.begin() as session:
            session.execute(sa.update(Job).where(Job.id.in_(job_ids)).values(heartbeat_at=utcnow()))

    def finish(
        self,
        job_id: int,
        status: Status,
        result: dict[str, Any] | None,
        error: str | None,
        run_state: Status | None,
    ) -> None:
        with self._sessions.begin() as session:
            job = session.get_one(Job, job_id)
            now = utcnow()
            job.status, job.finished_at, job.heartbeat_at = status, now, now
            job.result, job.error = result, error
            job.message = error[:256] if error else status.value
            if status == Status.FINISHED:
                job.progress = 1.0
            if run_state is not None and job.run_id is not None:
                run = _set_run(session, job.run_id, run_state)
                run.error = error
                if status in (Status.FINISHED, Status.FAILED):
                    run.finished_at = now

    def interrupt_live_jobs(self) -> list[tuple[int, int | None]]:
        """Mark every queued or running job (and the run it owns) interrupted; used on start-up."""
        with self._sessions.begin() as session:
            jobs = session.scalars(sa.select(Job).where(Job.status.in_(LIVE))).all()
            now = utcnow()
            for job in jobs:
                job.status, job.finished_at = Status.INTERRUPTED, now
                job.message = "interrupted: the server stopped while this job was live"
                if job.run_id is not None:
                    run = session.get(Run, job.run_id)
                    if run is not None and run.status in LIVE:
                        run.status = Status.INTERRUPTED
            orphans = session.scalars(sa.select(Run).where(Run.status == Status.RUNNING)).all()
            for run in orphans:
                run.status = Status.INTERRUPTED
            return [(job.id, job.run_id) for job in jobs]


def _set_run(session: Session, run_id: int, state: Status) -> Run:
    run = session.get_one(Run, run_id)
    run.status = state
    return run


def _describe(event: dict[str, Any]) -> str:
    """A one-line summary of a progress event for the job's ``message`` column."""
    kind = event.get("kind", "progress")
    done, total = event.get("done"), event.get("total")
    return f"{kind} {done}/{total}" if done is not None and total is not None else str(kind)
