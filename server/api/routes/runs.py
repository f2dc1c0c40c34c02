"""``/api/runs``: create (several methods or seeds at once), list, get, start, stop, resume."""

from __future__ import annotations

from collections.abc import Sequence

from fastapi import APIRouter, Query, status

from server.api.errors import errors
from server.api.params import PathId
from server.deps import LabDep, OperatorDep, ReadSessionDep, SessionDep
from server.lab import Lab
from server.schemas import (
    CheckpointPublic,
    JobPublic,
    Kitchen,
    Method,
    RobotPublic,
    RunCreateBody,
    RunDetail,
    RunPublic,
    StatusName,
)
from server.services import run_launch as launch
from server.services import runs as service
from storage import crud
from storage.models import Job, Run, Status

router = APIRouter(prefix="/runs", tags=["runs"])


def publish(session, runs: Sequence[Run]) -> list[RunPublic]:
    ids = [run.id for run in runs]
    counts = service.trajectory_counts(session, ids)
    jobs = service.latest_jobs(session, ids)
    human = service.human_counts(session, ids)
    robots = service.robot_counts(session, ids)
    return [
        RunPublic.model_validate(run).model_copy(
            update={
                "trajectory_count": counts.get(run.id, (0, 0))[0],
                "success_count": counts.get(run.id, (0, 0))[1],
                "labelled_count": human[run.id][0],
                "human_success_count": human[run.id][1],
                "total_trajectories": service.total_trajectories(run),
                "job_id": jobs.get(run.id),
                "robots": len(robots.get(run.id, [])),
            }
        )
        for run in runs
    ]


def _start(lab: Lab, run_id: int, operator: str) -> JobPublic:
    """Queue the run's exploration job for ``operator``; the job as the API shows it."""
    job_id = launch.start_exploration(lab, run_id, operator=operator)
    with lab.read_sessions() as reader:
        return JobPublic.model_validate(reader.get_one(Job, job_id))


@router.post("", response_model=list[RunPublic], status_code=status.HTTP_201_CREATED, responses=errors(409))
def create_runs(body: RunCreateBody, session: SessionDep, lab: LabDep, operator: OperatorDep) -> list[RunPublic]:
    """One run per (method, seed); with ``start`` (the default) each is queued for exploration at once."""
    return publish(session, launch.create_runs(session, lab, body, operator=operator.name))


@router.get("", response_model=list[RunPublic])
def list_runs(
    session: ReadSessionDep,
    method: Method | None = None,
    kitchen: Kitchen | None = None,
    status: StatusName | None = None,
    include_reach: bool = Query(default=False, description="also the companion runs holding goal-reaching trials"),
    limit: int = Query(default=1000, ge=1, le=10_000),
) -> list[RunPublic]:
    """Exploration runs, newest first."""
    runs = crud.list_runs(session, status=Status(status) if status else None, method=method, kitchen=kitchen, limit=limit)
    return publish(session, [run for run in runs if include_reach or not service.is_reach_run(run)])


@router.get("/{run_id}", response_model=RunDetail)
def get_run(run_id: PathId, session: ReadSessionDep) -> RunDetail:
    run = service.get_run(session, run_id)
    public = publish(session, [run])[0]
    robots = [RobotPublic(robot=robot, trajectories=count, weights_version=version)
              for robot, count, version in service.robot_counts(session, [run_id]).get(run_id, [])]
    return RunDetail(**public.model_dump(), config=run.config, checkpoints=len(crud.list_checkpoints(session, run_id)),
                     robot_counts=robots)


@router.get("/{run_id}/checkpoints", response_model=list[CheckpointPublic])
def list_checkpoints(run_id: PathId, session: ReadSessionDep) -> list[CheckpointPublic]:
    """The run's saved training states, by step (the newest is what a resume continues from)."""
    service.get_run(session, run_id)
    return [CheckpointPublic.model_validate(checkpoint) for checkpoint in crud.list_checkpoints(session, run_id)]


@router.post("/{run_id}/start", response_model=JobPublic, status_code=status.HTTP_202_ACCEPTED, responses=errors(409))
def start_run(run_id: PathId, session: ReadSessionDep, lab: LabDep, operator: OperatorDep) -> JobPublic:
    """Queue a run that was created without starting; 409 if it is live or has started before."""
    run = service.get_run(session, run_id)
    service.check_startable(run, resume=False)
    return _start(lab, run_id, operator.name)


@router.post("/{run_id}/resume", response_model=JobPublic, status_code=status.HTTP_202_ACCEPTED, responses=errors(409))
def resume_run(run_id: PathId, session: ReadSessionDep, lab: LabDep, operator: OperatorDep) -> JobPublic:
    """Continue a stopped, interrupted or failed run from its last checkpoint."""
    run = service.get_run(session, run_id)
    service.check_startable(run, resume=True)
    return _start(lab, run_id, operator.name)


@router.post("/{run_id}/stop", response_model=RunPublic, status_code=status.HTTP_202_ACCEPTED, responses=errors(409))
def stop_run(run_id: PathId, session: SessionDep, lab: LabDep, operator: OperatorDep) -> RunPublic:
    """Ask a live run to stop at its next safe point (it checkpoints first); it then reads "stopped"."""
    run = service.get_run(session, run_id)
    service.check_stoppable(run)
    job_id = lab.jobs.live_job_of_run(run_id)
    if job_id is None:
        # Queued without a job (created with start=false): nothing runs, so it stops at once.
        run = crud.update_run(session, run_id, status=Status.STOPPED)
    else:
        session.rollback()
        lab.jobs.cancel(job_id)
    return publish(session, [run])[0]
