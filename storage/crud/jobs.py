"""Background jobs: create, report progress and heartbeats, finish, list, and recover after a crash."""

from __future__ import annotations

from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.crud.runs import ENDED
from storage.models import Job, Run, Status, utcnow

LIVE = (Status.QUEUED, Status.RUNNING)


def create_job(
    session: Session, kind: str, params: dict[str, Any] | None = None, run_id: int | None = None,
    operator: str | None = None,
) -> Job:
    """A new queued job of ``kind`` (explore, reach, segmenter...), optionally owning a run; ``operator``
    names who submitted it."""
    job = Job(kind=kind, params=params or {}, run_id=run_id, status=Status.QUEUED, message="queued", operator=operator)
    session.add(job)
    session.commit()
    return job


def get_job(session: Session, job_id: int) -> Job | None:
    return session.get(Job, job_id)


def list_jobs(
    session: Session,
    *,
    status: Status | None = None,
    kind: str | None = None,
    run_id: int | None = None,
    limit: int = 100,
) -> list[Job]:
    """Jobs, newest first, optionally filtered."""
    query = sa.select(Job)
    for column, value in ((Job.status, status), (Job.kind, kind), (Job.run_id, run_id)):
        if value is not None:
            query = query.where(column == value)
    return list(session.scalars(query.order_by(Job.id.desc()).limit(limit)))


def update_job(
    session: Session,
    job_id: int,
    *,
    status: Status | None = None,
    progress: float | None = None,
    message: str | None = None,
    error: str | None = None,
    result: dict[str, Any] | None = None,
) -> Job:
    """Change a job's state; every update is also a heartbeat, and status changes stamp start/finish times."""
    job = session.get(Job, job_id)
    if job is None:
        raise KeyError(f"no job {job_id}")
    now = utcnow()
    job.heartbeat_at = now
    if status is not None:
        job.status = Status(status)
        if job.status == Status.RUNNING and job.started_at is None:
            job.started_at = now
        if job.status in ENDED:
            job.finished_at = now
    if progress is not None:
        assert 0.0 <= progress <= 1.0, progress
        job.progress = progress
    if message is not None:
        job.message = message[:256]
    if error is not None:
        job.error = error
    if result is not None:
        job.result = result
    session.commit()
    return job


def heartbeat(session: Session, job_ids: list[int]) -> None:
    """Stamp the jobs as alive now."""
    if job_ids:
        session.execute(sa.update(Job).where(Job.id.in_(job_ids)).values(heartbeat_at=utcnow()))
        session.commit()


def interrupt_live_jobs(session: Session) -> list[int]:
    """On start: mark queued and running jobs, and running runs, interrupted; returns the job ids."""
    now = utcnow()
    job_ids = list(session.scalars(sa.select(Job.id).where(Job.status.in_(LIVE))))
    if job_ids:
        session.execute(
            sa.update(Job)
            .where(Job.id.in_(job_ids))
            .values(status=Status.INTERRUPTED, finished_at=now, message="interrupted: the lab stopped")
        )
    session.execute(sa.update(Run).where(Run.status == Status.RUNNING).values(status=Status.INTERRUPTED))
    session.commit()
    return job_ids
