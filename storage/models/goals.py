"""Goal images and the trials of reaching them zero-shot from a run's exploration data."""

from __future__ import annotations

from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column, relationship

from storage.models.base import NEVER_REUSE_IDS, Base, utcnow


class Goal(Base):
    """A goal image, uploaded by an operator or captured from the simulator.

    A captured goal also keeps the target object's state (and the simulator snapshot) at capture,
    so the oracle can judge whether a trial reached it.
    """

    __tablename__ = "goals"
    __table_args__ = NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(sa.String(128), default="")
    kitchen: Mapped[str] = mapped_column(sa.String(32))
    target: Mapped[str] = mapped_column(sa.String(32))
    source: Mapped[str] = mapped_column(sa.String(16))
    image_png: Mapped[bytes]
    object_state: Mapped[list[Any] | None] = mapped_column(sa.JSON)
    sim_state: Mapped[bytes | None]
    # Who uploaded or captured it: an operator's name (None from the command line or for older rows).
    operator: Mapped[str | None] = mapped_column(sa.String(64), index=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    trials: Mapped[list[GoalTrial]] = relationship(
        back_populates="goal", order_by="GoalTrial.trial", passive_deletes=True
    )


class GoalTrial(Base):
    """One of the attempts (10 in the protocol) at reaching a goal with a run's data."""

    __tablename__ = "goal_trials"
    __table_args__ = (sa.UniqueConstraint("goal_id", "run_id", "trial"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    goal_id: Mapped[int] = mapped_column(sa.ForeignKey("goals.id", ondelete="CASCADE"))
    run_id: Mapped[int] = mapped_column(sa.ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    trial: Mapped[int]
    trajectory_id: Mapped[int | None] = mapped_column(sa.ForeignKey("trajectories.id", ondelete="SET NULL"))
    distance: Mapped[float | None]
    oracle_success: Mapped[bool | None]
    human_success: Mapped[bool | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    goal: Mapped[Goal] = relationship(back_populates="trials")
