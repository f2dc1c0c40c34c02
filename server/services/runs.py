"""Runs: creation from a preset, their trajectory counts and jobs, and the start/stop/resume rules."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Session

from server.errors import Conflict, NotFound
from storage import crud
from storage.models import Job, Run, Status
from storage.models import Trajectory as TrajectoryRow

LIVE = (Status.QUEUED, Status.RUNNING)
RESUMABLE = (Status.STOPPED, Status.INTERRUPTED, Status.FAILED)


def resolve_config(preset: str, kitchen: str, target: str, method: str, seed: int, trajectories: int | None) -> dict[str, Any]:
    """The run's full exploration config, resolved as ``alan explore`` resolves it."""
    from core.explore import explore_config

    return explore_config(preset, kitchen, target, method, seed=seed, trajectories=trajectories).to_dict()


def create_run(session: Session, config: dict[str, Any], name: str, operator: str | None = None) -> Run:
    """A queued run of ``config``, attributed to ``operator`` (None from the command line)."""
    return crud.create_run(
        session,
        kitchen=config["kitchen"],
        target=config["target"],
        method=config["method"],
        preset=config["preset"],
        seed=config["seed"],
        config=config,
        name=name,
        operator=operator,
    )


def get_run(session: Session, run_id: int) -> Run:
    run = crud.get_run(session, run_id)
    if run is None:
        raise NotFound(f"no run with id {run_id}")
    return run


def is_reach_run(run: Run) -> bool:
    """Goal-reaching trials live in a companion run of their source run (``server.services.reach``); it is
    no exploration run, so listings and success curves leave it out unless asked."""
    return "reach" in (run.config or {})


def total_trajectories(run: Run) -> int:
    """How many trajectories the run's config plans, the random phase included."""
    schedule = run.config.get("schedule", {})
    return int(schedule.get("random_trajectories", 0)) + int(schedule.get("explore_trajectories", 0))


def robot_counts(session: Session, run_ids: Sequence[int]) -> dict[int, list[tuple[int, int, int | None]]]:
    """run id -> (robot, stored trajectories, newest weights version) per robot of a sampling fleet that stored
    trajectories in it, by robot; a run sampled by its own loop has none."""
    if not run_ids:
        return {}
    rows = session.execute(
        sa.select(TrajectoryRow.run_id, TrajectoryRow.robot, sa.func.count(TrajectoryRow.id),
                  sa.func.max(TrajectoryRow.weights_version))
        .where(TrajectoryRow.run_id.in_(run_ids), TrajectoryRow.robot.is_not(None))
        .group_by(TrajectoryRow.run_id, TrajectoryRow.robot)
        .order_by(TrajectoryRow.run_id, TrajectoryRow.robot)
    ).all()
    robots: dict[int, list[tuple[int, int, int | None]]] = {}
    for run_id, robot, count, version in rows:
        assert robot is not None, "the query keeps fleet robots only"
        robots.setdefault(run_id, []).append((int(robot), int(count), None if version is None else int(version)))
    return robots


def trajectory_counts(session: Session, run_ids: Sequence[int]) -> dict[int, tuple[int, int]]:
    """run id -> (stored trajectories, oracle successes)."""
    if not run_ids:
        return {}
    rows = session.execute(
        sa.select(
            TrajectoryRow.run_id,
            sa.func.count(TrajectoryRow.id),
            sa.func.coalesce(sa.func.sum(sa.case((TrajectoryRow.success, 1), else_=0)), 0),
        )
        .where(TrajectoryRow.run_id.in_(run_ids))
        .group_by(TrajectoryRow.run_id)
    ).all()
    return {run_id: (int(count), int(successes)) for run_id, count, successes in rows}


def human_counts(session: Session, run_ids: Sequence[int]) -> dict[int, tuple[int, int]]:
    """run id -> (trajectories labelled, successes by the labels' majority), how the human curves count."""
    counts = {}
    for run_id in run_ids:
        verdicts = crud.human_verdicts(session, run_id)
        counts[run_id] = (len(verdicts), sum(verdicts.values()))
    return counts


def latest_jobs(session: Session, run_ids: Sequence[int]) -> dict[int, int]:
    """run id -> id of the newest exploration job of the run."""
    if not run_ids:
        return {}
    rows = session.execute(
        sa.select(Job.run_id, sa.func.max(Job.id))
        .where(Job.run_id.in_(run_ids), Job.kind == "explore")
        .group_by(Job.run_id)
    ).all()
    return {run_id: job_id for run_id, job_id in rows if run_id is not None}


def check_startable(run: Run, resume: bool) -> None:
    """409 unless the run may be started (queued and never started) or resumed (stopped, interrupted, failed)."""
    if resume:
        if run.status not in RESUMABLE:
            raise Conflict(f"run {run.id} is {run.status.value}; only stopped, interrupted or failed runs resume")
    elif run.status != Status.QUEUED or run.started_at is not None:
        raise Conflict(f"run {run.id} is {run.status.value} and has started before; resume it instead")


def check_stoppable(run: Run) -> None:
    if run.status not in LIVE:
        raise Conflict(f"run {run.id} is {run.status.value}; only queued or running runs stop")
