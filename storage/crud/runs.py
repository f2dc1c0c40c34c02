"""Runs: create, read, list, update their life cycle, and mark the ones a crash left running."""

from __future__ import annotations

from typing import Any, TypedDict, Unpack

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.db import rows_affected
from storage.models import Run, Status, utcnow


class RunChanges(TypedDict, total=False):
    """The fields ``update_run`` may change (a status given by name is converted)."""

    name: str
    status: Status | str
    progress: float
    error: str | None
    config: dict[str, Any]


UPDATABLE_RUN_FIELDS = frozenset(RunChanges.__annotations__)
ENDED = frozenset({Status.STOPPED, Status.INTERRUPTED, Status.FINISHED, Status.FAILED})


def create_run(
    session: Session,
    *,
    kitchen: str,
    target: str,
    method: str,
    preset: str,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    name: str = "",
    operator: str | None = None,
) -> Run:
    """A new queued run; ``operator`` names who created it (None from the command line)."""
    run = Run(
        kitchen=kitchen,
        target=target,
        method=method,
        preset=preset,
        seed=seed,
        config=config or {},
        name=name,
        operator=operator,
        status=Status.QUEUED,
    )
    session.add(run)
    session.commit()
    return run


def get_run(session: Session, run_id: int) -> Run | None:
    return session.get(Run, run_id)


def list_runs(
    session: Session,
    *,
    status: Status | None = None,
    method: str | None = None,
    kitchen: str | None = None,
    target: str | None = None,
    offset: int = 0,
    limit: int = 100,
) -> list[Run]:
    """Runs, newest first, optionally filtered."""
    query = sa.select(Run)
    for column, value in (
        (Run.status, status),
        (Run.method, method),
        (Run.kitchen, kitchen),
        (Run.target, target),
    ):
        if value is not None:
            query = query.where(column == value)
    return list(session.scalars(query.order_by(Run.id.desc()).offset(offset).limit(limit)))


def update_run(session: Session, run_id: int, **changes: Unpack[RunChanges]) -> Run:
    """Change some of name, status, progress, error, config; status changes stamp started/finished times."""
    unknown = set(changes) - UPDATABLE_RUN_FIELDS
    if unknown:
        raise ValueError(
            f"cannot update run fields {sorted(unknown)}; allowed: {sorted(UPDATABLE_RUN_FIELDS)}"
        )
    run = session.get(Run, run_id)
    if run is None:
        raise KeyError(f"no run {run_id}")
    for field, value in changes.items():
        setattr(run, field, value)
    if "status" in changes:
        run.status = Status(changes["status"])
        if run.status == Status.RUNNING and run.started_at is None:
            run.started_at = utcnow()
        if run.status in ENDED:
            run.finished_at = utcnow()
    session.commit()
    return run


def delete_run(session: Session, run_id: int) -> bool:
    """Delete a run with its trajectories, labels, checkpoints rows and metrics; False when absent."""
    deleted = rows_affected(session, sa.delete(Run).where(Run.id == run_id))
    session.commit()
    return bool(deleted)


def interrupt_running_runs(session: Session) -> int:
    """Mark every running run interrupted (the process that ran it is gone); returns how many."""
    count = rows_affected(session,
        sa.update(Run)
        .where(Run.status == Status.RUNNING)
        .values(status=Status.INTERRUPTED, updated_at=utcnow())
    )
    session.commit()
    return count
