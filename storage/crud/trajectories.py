"""Listing and counting trajectories' metadata with the filters the dashboard offers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.models import Label, Run, Trajectory


@dataclass(frozen=True)
class TrajectoryFilter:
    """Which trajectories to list; ``None`` means "any".

    ``labelled`` asks whether a current label exists (by ``labeller`` when given, else by anyone);
    ``success`` is the oracle's verdict.
    """

    run_id: int | None = None
    method: str | None = None
    phase: str | None = None
    labelled: bool | None = None
    labeller: str | None = None
    success: bool | None = None

    def apply(self, query: sa.Select) -> sa.Select:
        if self.run_id is not None:
            query = query.where(Trajectory.run_id == self.run_id)
        if self.method is not None:
            query = query.where(Trajectory.run_id.in_(sa.select(Run.id).where(Run.method == self.method)))
        if self.phase is not None:
            query = query.where(Trajectory.phase == self.phase)
        if self.success is not None:
            query = query.where(Trajectory.success == self.success)
        if self.labelled is not None:
            label = sa.select(Label.id).where(Label.trajectory_id == Trajectory.id)
            if self.labeller is not None:
                label = label.where(Label.labeller == self.labeller)
            query = query.where(label.exists() if self.labelled else ~label.exists())
        return query


Order = Literal["index", "change", "newest"]

ORDERINGS = {
    "index": (Trajectory.run_id, Trajectory.index),
    "change": (Trajectory.change_total.desc(), Trajectory.id),
    "newest": (Trajectory.id.desc(),),
}

SUMMARY_COLUMNS = (
    Trajectory.id,
    Trajectory.run_id,
    Trajectory.index,
    Trajectory.phase,
    Trajectory.length,
    Trajectory.change_total,
    Trajectory.success,
    Trajectory.event,
)


def list_trajectories(
    session: Session,
    where: TrajectoryFilter = TrajectoryFilter(),
    *,
    order: Order = "index",
    offset: int = 0,
    limit: int = 100,
) -> list[Trajectory]:
    """Trajectory metadata objects (no arrays, no frames): by run and index, by total change, or newest first."""
    query = where.apply(sa.select(Trajectory)).order_by(*ORDERINGS[order]).offset(offset).limit(limit)
    return list(session.scalars(query))


def list_trajectory_summaries(
    session: Session,
    where: TrajectoryFilter = TrajectoryFilter(),
    *,
    label_of: str | None = None,
    order: Order = "index",
    offset: int = 0,
    limit: int = 100,
) -> list[sa.Row]:
    """What a listing shows, as rows rather than objects (several times faster for thousands of rows).

    Columns: id, run_id, index, phase, length, change_total, success, event (no timestamps: parsing
    them would double the time), and with
    ``label_of`` a ``label`` column: that labeller's current verdict (None when not labelled).
    """
    columns: list[sa.SQLColumnExpression[Any]] = list(SUMMARY_COLUMNS)
    if label_of is not None:
        verdict = (
            sa.select(Label.success)
            .where(Label.trajectory_id == Trajectory.id, Label.labeller == label_of)
            .scalar_subquery()
        )
        columns.append(verdict.label("label"))
    query = where.apply(sa.select(*columns)).order_by(*ORDERINGS[order]).offset(offset).limit(limit)
    return list(session.execute(query))


def count_trajectories(session: Session, where: TrajectoryFilter = TrajectoryFilter()) -> int:
    return session.scalar(where.apply(sa.select(sa.func.count()).select_from(Trajectory)))


def get_trajectory(session: Session, trajectory_id: int) -> Trajectory | None:
    return session.get(Trajectory, trajectory_id)


def get_trajectory_by_index(session: Session, run_id: int, index: int) -> Trajectory | None:
    return session.scalar(sa.select(Trajectory).where(Trajectory.run_id == run_id, Trajectory.index == index))
