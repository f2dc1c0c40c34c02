"""Trajectories as the API shows them: 404 for unknown ids, label counts and the caller's own labels."""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from sqlalchemy.orm import Session

from server.errors import NotFound
from storage import crud
from storage.models import Label, Run
from storage.models import Trajectory as TrajectoryRow


def get_trajectory(session: Session, trajectory_id: int) -> TrajectoryRow:
    row = crud.get_trajectory(session, trajectory_id)
    if row is None:
        raise NotFound(f"no trajectory with id {trajectory_id}")
    return row


def methods_of(session: Session, run_ids: Sequence[int]) -> dict[int, str]:
    if not run_ids:
        return {}
    return dict(session.execute(sa.select(Run.id, Run.method).where(Run.id.in_(set(run_ids)))).all())


def label_counts(session: Session, trajectory_ids: Sequence[int]) -> dict[int, int]:
    if not trajectory_ids:
        return {}
    rows = session.execute(
        sa.select(Label.trajectory_id, sa.func.count(Label.id))
        .where(Label.trajectory_id.in_(trajectory_ids))
        .group_by(Label.trajectory_id)
    ).all()
    return {trajectory_id: int(count) for trajectory_id, count in rows}


def labels_of(session: Session, trajectory_ids: Sequence[int], labeller: str) -> dict[int, Label]:
    """The ``labeller``'s current label of each of the trajectories that has one."""
    if not trajectory_ids:
        return {}
    labels = session.scalars(
        sa.select(Label).where(Label.trajectory_id.in_(trajectory_ids), Label.labeller == labeller)
    ).all()
    return {label.trajectory_id: label for label in labels}
