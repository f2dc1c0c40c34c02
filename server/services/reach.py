"""Goal reaching against the lab's store: the trial sink, reaching a stored goal with a run, the results table,
and the checks before reach jobs are queued."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import sqlalchemy as sa
from sqlalchemy.orm import Session

from core.types import Cancelled, ProgressCallback
from server.errors import Conflict, Unprocessable
from server.services.goals import get_goal
from server.services.runs import LIVE, get_run, trajectory_counts
from storage import crud
from storage.db import session_factory
from storage.models import Goal, GoalTrial, Run
from storage.store import TrajectoryStore

if TYPE_CHECKING:
    from core.goals import GoalSpec, ReachConfig, RunContext, TrialResult
    from core.goals.goal import GoalSource


class StoreTrialSink:
    """``core.goals.TrialSink`` over the lab's store.

    Trials go into a companion run of the source run (same kitchen, target, method and preset, its
    config saying ``{"reach": {"source_run": R, "goal_id": G}}``), created on the first trial, so
    the exploration run's trajectory count, replay and resume never see goal-phase data. Each trial
    gets its GoalTrial row (run_id = the source run, whose method the results table reports).
    """

    def __init__(self, engine: sa.Engine, store: TrajectoryStore, total: int, operator: str | None = None) -> None:
        self.sessions = session_factory(engine)
        self.operator = operator  # the companion run is attributed to whoever asked for the reaching
        self.store = store
        self.total = total
        self.reach_run_id: int | None = None

    def record(self, goal: GoalSpec, run: RunContext, result: TrialResult) -> int:
        assert goal.goal_id is not None, "the goal is a stored one"
        if self.reach_run_id is None:
            self.reach_run_id = self._create_reach_run(goal, run)
        trajectory_id = self.store.append(self.reach_run_id, result.trial, result.trajectory)
        with self.sessions() as session:
            crud.add_goal_trial(session, goal_id=goal.goal_id, run_id=run.run_id, trial=result.trial,
                                trajectory_id=trajectory_id, distance=result.match.distance,
                                oracle_success=result.oracle_success)
            crud.update_run(session, self.reach_run_id, progress=(result.trial + 1) / self.total)
        return trajectory_id

    def finish(self, status: str) -> None:
        """Mark the companion run ended (``finished``, ``stopped`` or ``failed``)."""
        if self.reach_run_id is not None:
            with self.sessions() as session:
                crud.update_run(session, self.reach_run_id, status=status)

    def _create_reach_run(self, goal: GoalSpec, run: RunContext) -> int:
        with self.sessions() as session:
            source = crud.get_run(session, run.run_id)
            reach = crud.create_run(
                session, kitchen=run.kitchen, target=run.target, method=run.method,
                preset=source.preset if source is not None else "", seed=run.seed,
                config={"reach": {"source_run": run.run_id, "goal_id": goal.goal_id}},
                name=f"reach goal {goal.goal_id} with run {run.run_id}", operator=self.operator,
            )
            crud.update_run(session, reach.id, status="running")
            return reach.id


def goal_spec_from_row(goal: Goal, size: int) -> GoalSpec:
    """A stored Goal row -> ``core.goals.GoalSpec`` with its image at ``size`` x ``size``."""
    from core.goals import GoalSpec, decode_goal_image

    state = None if goal.object_state is None else np.asarray(goal.object_state, dtype=np.float32)
    return GoalSpec(image=decode_goal_image(goal.image_png, size), kitchen=goal.kitchen, target=goal.target,
                    source=cast("GoalSource", goal.source), object_state=state, goal_id=goal.id, name=goal.name)


def reach_stored_goal(engine: sa.Engine, data_dir: Path, goal_id: int, run_id: int, config: ReachConfig | None = None,
                      progress: ProgressCallback | None = None, should_stop: Callable[[], bool] | None = None,
                      device: str | None = None, replace: bool = False, operator: str | None = None) -> dict[str, Any]:
    """Reach stored goal ``goal_id`` with run ``run_id`` (its folder under ``data_dir``): load both, run
    ``core.goals.run_reach`` into the store. Raises ValueError when the goal belongs to another kitchen or
    already has trials with this run (unless ``replace``, which deletes those trial rows first),
    FileNotFoundError when the run has no checkpoint yet."""
    from core.goals import ReachConfig, load_run_context, run_reach

    store = TrajectoryStore(engine)
    goal_row = _goal_without_earlier_trials(engine, goal_id, run_id, replace)
    run = load_run_context(run_id, store, data_dir=data_dir, device=device, progress=progress)
    if goal_row.kitchen != run.kitchen:
        raise ValueError(f"goal {goal_id} is in {goal_row.kitchen}, run {run_id} explored {run.kitchen}")
    goal = goal_spec_from_row(goal_row, run.trajectories[0][1].frames.shape[1] if run.trajectories else 128)
    config = config or ReachConfig()
    sink = StoreTrialSink(engine, store, config.trials, operator)
    try:
        summary = run_reach(goal, run, sink, config, progress, should_stop)
    except Cancelled:
        sink.finish("stopped")
        raise
    except BaseException:
        sink.finish("failed")
        raise
    sink.finish("finished")
    summary["reach_run_id"] = sink.reach_run_id
    return summary


def _goal_without_earlier_trials(engine: sa.Engine, goal_id: int, run_id: int, replace: bool) -> Goal:
    """The goal's row; ValueError for an unknown goal, or for one with trials of this run already unless
    ``replace``, which deletes those trial rows."""
    with session_factory(engine)() as session:
        goal = crud.get_goal(session, goal_id)
        if goal is None:
            raise ValueError(f"no goal {goal_id}")
        earlier = crud.list_goal_trials(session, goal_id=goal_id, run_id=run_id)
        if earlier and not replace:
            raise ValueError(f"goal {goal_id} already has {len(earlier)} trials with run {run_id}; pass replace")
        if earlier:
            session.execute(sa.delete(GoalTrial).where(GoalTrial.goal_id == goal_id, GoalTrial.run_id == run_id))
            session.commit()
        return goal


def stored_table(session: Session) -> dict[str, Any]:
    """Table I over every stored trial: {method: {target: Cell}} (human labels override the oracle)."""
    from core.goals import TrialRecord, success_table

    rows = session.execute(
        sa.select(Run.method, Goal.target, GoalTrial.oracle_success, GoalTrial.human_success)
        .join(Run, GoalTrial.run_id == Run.id).join(Goal, GoalTrial.goal_id == Goal.id)
    ).all()
    return success_table(TrialRecord(*row) for row in rows)


def check_reachable(session: Session, goal_id: int, run_ids: list[int]) -> None:
    """Before reach jobs are queued: NotFound for an unknown goal or run, Unprocessable for a run of
    another kitchen, Conflict for a run that is still exploring or has no trajectories to retrieve from."""
    goal = get_goal(session, goal_id)
    counts = trajectory_counts(session, run_ids)
    for run_id in run_ids:
        run = get_run(session, run_id)
        if run.kitchen != goal.kitchen:
            raise Unprocessable(f"goal {goal.id} is in {goal.kitchen}; run {run_id} explored {run.kitchen}")
        if run.status in LIVE:
            raise Conflict(f"run {run_id} is {run.status.value}; stop it or let it finish before reaching goals")
        if counts.get(run_id, (0, 0))[0] == 0:
            raise Conflict(f"run {run_id} has no trajectories to retrieve from")
