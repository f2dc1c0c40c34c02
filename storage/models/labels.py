"""Human judgements of trajectories: the current label of each labeller, and every label ever given."""

from __future__ import annotations

from datetime import datetime

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column

from storage.models.base import Base, utcnow


class Label(Base):
    """The current verdict of one labeller (an operator's name) on one trajectory: one row per pair."""

    __tablename__ = "labels"
    __table_args__ = (sa.UniqueConstraint("trajectory_id", "labeller"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    trajectory_id: Mapped[int] = mapped_column(sa.ForeignKey("trajectories.id", ondelete="CASCADE"))
    labeller: Mapped[str] = mapped_column(sa.String(64), index=True)
    success: Mapped[bool]
    note: Mapped[str] = mapped_column(sa.Text, default="")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow)


class LabelRevision(Base):
    """One label as it was given; the history is append-only, the latest revision equals the Label row."""

    __tablename__ = "label_revisions"
    __table_args__ = (sa.Index("ix_label_revisions_trajectory_labeller", "trajectory_id", "labeller"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    trajectory_id: Mapped[int] = mapped_column(sa.ForeignKey("trajectories.id", ondelete="CASCADE"))
    labeller: Mapped[str] = mapped_column(sa.String(64))
    success: Mapped[bool]
    note: Mapped[str] = mapped_column(sa.Text, default="")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
