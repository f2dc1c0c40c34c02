"""Goals (uploaded or captured images) and the trials of reaching them."""

from __future__ import annotations

from typing import Literal, TypedDict, Unpack

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.db import rows_affected
from storage.models import Goal, GoalTrial


class GoalTrialChanges(TypedDict, total=False):
    """The fields ``update_goal_trial`` may change."""

    trajectory_id: int | None
    distance: float | None
    oracle_success: bool | None
    human_success: bool | None


UPDATABLE_TRIAL_FIELDS = frozenset(GoalTrialChanges.__annotations__)


def create_goal(
    session: Session,
    *,
    kitchen: str,
    target: str,
    source: Literal["uploaded", "captured"],
    image_png: bytes,
    name: str = "",
    object_state: list[float] | None = None,
    sim_state: bytes | None = None,
    operator: str | None = None,
) -> Goal:
    """A new goal; a captured one should carry the target object's state and the simulator snapshot.
    ``operator`` names who uploaded or captured it (None from the command line)."""
    if source not in ("uploaded", "captured"):
        raise ValueError(f"goal source must be 'uploaded' or 'captured', not {source!r}")
    goal = Goal(
        kitchen=kitchen,
        target=target,
        source=source,
        image_png=image_png,
        name=name,
        object_state=object_state,
        sim_state=sim_state,
        operator=operator,
    )
    session.add(goal)
    session.commit()
    return goal


def get_goal(session: Session, goal_id: int) -> Goal | None:
    return session.get(Goal, goal_id)


def list_goals(session: Session, *, kitchen: str | None = None, target: str | None = None) -> list[Goal]:
    """Goals, newest first."""
    query = sa.select(Goal)
    if kitchen is not None:
        query = query.where(Goal.kitchen == kitchen)
    if target is not None:
        query = query.where(Goal.target == target)
    return list(session.scalars(query.order_by(Goal.id.desc())))


def delete_goal(session: Session, goal_id: int) -> bool:
    """Delete a goal and its trials; False when absent."""
    deleted = rows_affected(session, sa.delete(Goal).where(Goal.id == goal_id))
    session.commit()
    return bool(deleted)


def add_goal_trial(
    session: Session,
    *,
    goal_id: int,
    run_id: int,
    trial: int,
    trajectory_id: int | None = None,
    distance: float | None = None,
    oracle_success: bool | None = None,
) -> GoalTrial:
    """Record one trial of reaching ``goal_id`` with run ``run_id``'s data (unique per goal, run, trial)."""
    row = GoalTrial(
        goal_id=goal_id,
        run_id=run_id,
        trial=trial,
        trajectory_id=trajectory_id,
        distance=distance,
        oracle_success=oracle_success,
    )
    session.add(row)
    session.commit()
    return row


def update_goal_trial(session: Session, trial_id: int, **changes: Unpack[GoalTrialChanges]) -> GoalTrial:
    """Change some of trajectory_id, distance, oracle_success, human_success (the operator's verdict)."""
    unknown = set(changes) - UPDATABLE_TRIAL_FIELDS
    if unknown:
        raise ValueError(f"cannot update goal trial fields {sorted(unknown)}")
    row = session.get(GoalTrial, trial_id)
    if row is None:
        raise KeyError(f"no goal trial {trial_id}")
    for field, value in changes.items():
        setattr(row, field, value)
    session.commit()
    return row


def list_goal_trials(
    session: Session, *, goal_id: int | None = None, run_id: int | None = None
) -> list[GoalTrial]:
    """Trials by goal, run and trial index."""
    query = sa.select(GoalTrial)
    if goal_id is not None:
        query = query.where(GoalTrial.goal_id == goal_id)
    if run_id is not None:
        query = query.where(GoalTrial.run_id == run_id)
    return list(session.scalars(query.order_by(GoalTrial.goal_id, GoalTrial.run_id, GoalTrial.trial)))
