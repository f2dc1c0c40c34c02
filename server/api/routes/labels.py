"""Labels: set or change one as the calling operator, its history, agreement with the oracle and between labellers."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.params import PathId, QueryIds
from server.deps import LabDep, OperatorDep, ReadSessionDep
from server.schemas import Agreement, LabellerAgreement, LabelPublic, LabelSet, PairAgreement
from server.services import labels as service
from server.services.trajectories import get_trajectory
from storage import crud

router = APIRouter(tags=["labels"])


@router.put("/trajectories/{trajectory_id}/label", response_model=LabelPublic)
async def set_label(trajectory_id: PathId, body: LabelSet, lab: LabDep, operator: OperatorDep) -> LabelPublic:
    """The calling operator's verdict: coincidental success or not, with an optional note. Answered once
    committed (the server's label writer commits concurrent writes together)."""
    write = crud.LabelWrite(trajectory_id, operator.name, body.success, body.note)
    return LabelPublic.model_validate(await lab.labels.write(write))


@router.get("/trajectories/{trajectory_id}/labels", response_model=list[LabelPublic])
def current_labels(trajectory_id: PathId, session: ReadSessionDep) -> list[LabelPublic]:
    """Every labeller's current label of the trajectory."""
    get_trajectory(session, trajectory_id)
    return [LabelPublic.model_validate(label) for label in crud.current_labels(session, trajectory_id)]


@router.get("/trajectories/{trajectory_id}/labels/history", response_model=list[LabelPublic])
def label_history(trajectory_id: PathId, session: ReadSessionDep) -> list[LabelPublic]:
    """Every label ever given to the trajectory, oldest first."""
    get_trajectory(session, trajectory_id)
    return [LabelPublic.model_validate(revision) for revision in crud.label_history(session, trajectory_id)]


@router.get("/labels/agreement", response_model=Agreement)
def agreement(
    session: ReadSessionDep,
    run_id: QueryIds = [],  # noqa: B006 - FastAPI reads list defaults per request
) -> Agreement:
    """Each labeller against the oracle, and each pair of labellers on what both labelled."""
    labellers, pairs = service.agreement(session, run_id)
    return Agreement(
        labellers=[LabellerAgreement(**entry) for entry in labellers],
        pairs=[PairAgreement(**entry) for entry in pairs],
    )
