"""``/api/reach``: start goal reaching for a goal over one or more runs; the trials and their results."""

from __future__ import annotations

from fastapi import APIRouter, status

from server.api.errors import errors
from server.api.params import PathId, QueryId
from server.deps import LabDep, OperatorDep, ReadSessionDep, SessionDep
from server.errors import NotFound
from server.schemas import GoalTrialPublic, JobsStarted, LabelSet, ReachCreate
from server.services.reach import check_reachable
from storage import crud
from storage.models import GoalTrial

router = APIRouter(prefix="/reach", tags=["reach"])


@router.post("", response_model=JobsStarted, status_code=status.HTTP_202_ACCEPTED, responses=errors(404, 409))
def start_reach(body: ReachCreate, session: ReadSessionDep, lab: LabDep, operator: OperatorDep) -> JobsStarted:
    """One "reach" job per run. 404 for an unknown goal or run, 422 for a run of another kitchen,
    409 for a run that is still exploring or has no trajectories to retrieve from."""
    run_ids = list(dict.fromkeys(body.run_ids))
    check_reachable(session, body.goal_id, run_ids)
    session.rollback()
    params = body.model_dump(exclude={"run_ids"})
    return JobsStarted(job_ids=[lab.jobs.submit("reach", params, run_id=run_id, operator=operator.name)
                                for run_id in run_ids])


@router.get("", response_model=list[GoalTrialPublic])
def list_trials(session: ReadSessionDep, goal_id: QueryId = None, run_id: QueryId = None) -> list[GoalTrialPublic]:
    """Goal-reaching trials, optionally of one goal or one run."""
    trials = crud.list_goal_trials(session, goal_id=goal_id, run_id=run_id)
    return [GoalTrialPublic.model_validate(trial) for trial in trials]


@router.put("/trials/{trial_id}/label", response_model=GoalTrialPublic)
def label_trial(trial_id: PathId, body: LabelSet, session: SessionDep, operator: OperatorDep) -> GoalTrialPublic:
    """The operator's verdict on a trial (how uploaded goals, which have no oracle state, are judged)."""
    if session.get(GoalTrial, trial_id) is None:
        raise NotFound(f"no goal trial with id {trial_id}")
    return GoalTrialPublic.model_validate(crud.update_goal_trial(session, trial_id, human_success=body.success))
