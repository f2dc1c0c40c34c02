"""What training leaves behind: checkpoints and metric series (the dashboard's training curves)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.models import Checkpoint, Metric, utcnow


def add_checkpoint(
    session: Session, run_id: int, step: int, path: str, metrics: dict[str, Any] | None = None
) -> Checkpoint:
    """Record a checkpoint saved at ``step``; ``path`` is relative to ``$ALAN_DATA``."""
    checkpoint = Checkpoint(run_id=run_id, step=step, path=path, metrics=metrics or {})
    session.add(checkpoint)
    session.commit()
    return checkpoint


def list_checkpoints(session: Session, run_id: int) -> list[Checkpoint]:
    """The run's checkpoints by step."""
    return list(
        session.scalars(sa.select(Checkpoint).where(Checkpoint.run_id == run_id).order_by(Checkpoint.step))
    )


def latest_checkpoint(session: Session, run_id: int) -> Checkpoint | None:
    """The checkpoint with the highest step, the one to resume from."""
    return session.scalar(
        sa.select(Checkpoint).where(Checkpoint.run_id == run_id).order_by(Checkpoint.step.desc()).limit(1)
    )


def append_metrics(
    session: Session, run_id: int, points: Iterable[tuple[int, str, float]], time: datetime | None = None
) -> int:
    """Store many (step, name, value) points of a run in one insert; returns how many."""
    time = time or utcnow()
    rows = [
        {"run_id": run_id, "step": int(step), "name": name, "value": float(value), "time": time}
        for step, name, value in points
    ]
    if rows:
        session.execute(sa.insert(Metric), rows)
        session.commit()
    return len(rows)


def log_metrics(session: Session, run_id: int, step: int, values: Mapping[str, float]) -> int:
    """Store the named values of one step (``{"loss/model": 1.2, ...}``); returns how many."""
    return append_metrics(session, run_id, ((step, name, value) for name, value in values.items()))


def metric_names(session: Session, run_id: int) -> list[str]:
    """Names of the run's metric series, sorted."""
    return list(
        session.scalars(
            sa.select(Metric.name).where(Metric.run_id == run_id).distinct().order_by(Metric.name)
        )
    )


def metric_series(
    session: Session, run_id: int, name: str, after_step: int | None = None
) -> list[tuple[int, float, datetime]]:
    """The (step, value, time) points of one series by step; ``after_step`` returns only newer ones."""
    query = sa.select(Metric.step, Metric.value, Metric.time).where(
        Metric.run_id == run_id, Metric.name == name
    )
    if after_step is not None:
        query = query.where(Metric.step > after_step)
    return [(step, value, time) for step, value, time in session.execute(query.order_by(Metric.step, Metric.id))]


def metric_series_many(
    session: Session, run_ids: Iterable[int], names: Iterable[str]
) -> dict[int, dict[str, list[tuple[int, float]]]]:
    """run id -> name -> [(step, value)], for plotting several runs' curves side by side."""
    run_ids, names = list(run_ids), list(names)
    result: dict[int, dict[str, list[tuple[int, float]]]] = {
        run_id: {name: [] for name in names} for run_id in run_ids
    }
    query = (
        sa.select(Metric.run_id, Metric.name, Metric.step, Metric.value)
        .where(Metric.run_id.in_(run_ids), Metric.name.in_(names))
        .order_by(Metric.run_id, Metric.name, Metric.step, Metric.id)
    )
    for run_id, name, step, value in session.execute(query):
        result[run_id][name].append((step, value))
    return result
