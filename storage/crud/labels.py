"""Labels: set an operator's verdict on a trajectory (keeping history), read current labels and history."""

from __future__ import annotations

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.db import rows_affected
from storage.models import Label, LabelRevision, Trajectory, utcnow


def set_label(session: Session, trajectory_id: int, labeller: str, success: bool, note: str = "") -> Label:
    """Make ``success`` (with ``note``) the current label of ``labeller`` on the trajectory.

    The previous current label of that labeller, if any, is replaced; every call is kept as a revision.
    Raises KeyError when the trajectory does not exist.
    """
    if session.get(Trajectory, trajectory_id) is None:
        raise KeyError(f"no trajectory {trajectory_id}")
    now = utcnow()
    label = session.scalar(
        sa.select(Label).where(Label.trajectory_id == trajectory_id, Label.labeller == labeller)
    )
    if label is None:
        label = Label(trajectory_id=trajectory_id, labeller=labeller, created_at=now)
        session.add(label)
    label.success = bool(success)
    label.note = note
    label.updated_at = now
    session.add(
        LabelRevision(
            trajectory_id=trajectory_id, labeller=labeller, success=bool(success), note=note, created_at=now
        )
    )
    session.commit()
    return label


def current_labels(session: Session, trajectory_id: int) -> list[Label]:
    """The current label of each labeller on the trajectory, by labeller name."""
    return list(
        session.scalars(sa.select(Label).where(Label.trajectory_id == trajectory_id).order_by(Label.labeller))
    )


def get_label(session: Session, trajectory_id: int, labeller: str) -> Label | None:
    return session.scalar(
        sa.select(Label).where(Label.trajectory_id == trajectory_id, Label.labeller == labeller)
    )


def label_history(session: Session, trajectory_id: int, labeller: str | None = None) -> list[LabelRevision]:
    """Every label given on the trajectory (by ``labeller`` when given), oldest first."""
    query = sa.select(LabelRevision).where(LabelRevision.trajectory_id == trajectory_id)
    if labeller is not None:
        query = query.where(LabelRevision.labeller == labeller)
    return list(session.scalars(query.order_by(LabelRevision.id)))


def run_labels(session: Session, run_id: int, labeller: str | None = None) -> list[Label]:
    """Current labels on the run's trajectories, by trajectory index then labeller."""
    query = (
        sa.select(Label)
        .join(Trajectory, Label.trajectory_id == Trajectory.id)
        .where(Trajectory.run_id == run_id)
    )
    if labeller is not None:
        query = query.where(Label.labeller == labeller)
    return list(session.scalars(query.order_by(Trajectory.index, Label.labeller)))


def delete_label(session: Session, trajectory_id: int, labeller: str) -> bool:
    """Withdraw the labeller's current label (its revisions stay in the history); False when there was none."""
    deleted = rows_affected(
        session, sa.delete(Label).where(Label.trajectory_id == trajectory_id, Label.labeller == labeller)
    )
    session.commit()
    return bool(deleted)
