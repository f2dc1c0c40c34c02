"""Stored trajectories: searchable metadata, their arrays, and one PNG per frame."""

from __future__ import annotations

from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column, relationship

from storage.models.base import NEVER_REUSE_IDS, Base, utcnow
from storage.models.runs import Run


class Trajectory(Base):
    """What the lab lists and filters on; the arrays and frames live in their own tables so that
    listing thousands of trajectories reads a few small rows each."""

    __tablename__ = "trajectories"
    __table_args__ = (
        sa.UniqueConstraint("run_id", "index"),
        sa.Index("ix_trajectories_run_change", "run_id", "change_total"),
        NEVER_REUSE_IDS,
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int] = mapped_column(sa.ForeignKey("runs.id", ondelete="CASCADE"))
    index: Mapped[int]
    phase: Mapped[str] = mapped_column(sa.String(16))
    length: Mapped[int]
    height: Mapped[int]
    width: Mapped[int]
    change_total: Mapped[float]
    success: Mapped[bool] = mapped_column(index=True)
    event: Mapped[str | None] = mapped_column(sa.String(64))
    events: Mapped[dict[str, Any]] = mapped_column(default=dict)
    info: Mapped[dict[str, Any]] = mapped_column(default=dict)
    # Which robot of a sampling fleet collected it (None: the run's own sampler), and with which version of
    # the trainer's weights (0: the initial ones).
    robot: Mapped[int | None]
    weights_version: Mapped[int | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    run: Mapped[Run] = relationship()


class TrajectoryArrays(Base):
    """The numeric arrays of one trajectory, each encoded by ``storage.codecs.encode_array``."""

    __tablename__ = "trajectory_arrays"

    trajectory_id: Mapped[int] = mapped_column(
        sa.ForeignKey("trajectories.id", ondelete="CASCADE"), primary_key=True
    )
    actions: Mapped[bytes]
    proprio: Mapped[bytes]
    object_state: Mapped[bytes]
    change: Mapped[bytes]
    change_sum: Mapped[bytes]
    predicted_reward: Mapped[bytes | None]


class Frame(Base):
    """One observation x_t of a trajectory as a PNG, served to the browser as is."""

    __tablename__ = "frames"

    trajectory_id: Mapped[int] = mapped_column(
        sa.ForeignKey("trajectories.id", ondelete="CASCADE"), primary_key=True
    )
    t: Mapped[int] = mapped_column(primary_key=True)
    png: Mapped[bytes]
