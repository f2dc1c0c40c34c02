"""``/api/goals``: upload an image (multipart) or capture one in the simulator; list; get; the image."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Response, UploadFile, status
from starlette.concurrency import run_in_threadpool

from server.api.errors import errors
from server.api.params import PathId
from server.deps import LabDep, OperatorDep, ReadSessionDep
from server.schemas import GoalCaptureBody, GoalChangePublic, GoalPublic, Kitchen, Target
from server.services import goal_intake as intake
from server.services import goals as service
from storage import crud

router = APIRouter(prefix="/goals", tags=["goals"])


@router.post("", response_model=GoalPublic, status_code=status.HTTP_201_CREATED, responses=errors(415))
async def upload_goal(
    lab: LabDep,
    operator: OperatorDep,
    file: Annotated[UploadFile, File(description="PNG, JPEG, WebP or BMP")],
    kitchen: Annotated[Kitchen, Form()],
    target: Annotated[Target, Form()],
    name: Annotated[str, Form(max_length=128)] = "",
) -> GoalPublic:
    """Store an operator's goal image, centre-cropped and resized to the policy camera's size.

    413 over the byte or pixel cap, 415 for an unsupported type, 422 for a corrupt image or a target
    the kitchen does not have.
    """
    intake.check_target(kitchen, target)
    data = await service.read_capped(file, lab.settings.max_upload_bytes)
    goal = await run_in_threadpool(intake.store_upload, lab, kitchen, target, data, file.content_type, name,
                                   operator.name)
    return GoalPublic.model_validate(goal)


@router.post("/capture", response_model=GoalPublic, status_code=status.HTTP_201_CREATED)
def capture(body: GoalCaptureBody, lab: LabDep, operator: OperatorDep) -> GoalPublic:
    """Reset the kitchen, let the scripted expert reach the target's goal state, keep that frame."""
    return GoalPublic.model_validate(intake.store_capture(lab, body.kitchen, body.target, seed=body.seed, name=body.name,
                                                                  operator=operator.name))


@router.get("", response_model=list[GoalPublic])
def list_goals(
    session: ReadSessionDep, kitchen: Kitchen | None = None, target: Target | None = None
) -> list[GoalPublic]:
    """Newest first."""
    return [GoalPublic.model_validate(goal) for goal in crud.list_goals(session, kitchen=kitchen, target=target)]


@router.get("/{goal_id}", response_model=GoalPublic)
def get_goal(goal_id: PathId, session: ReadSessionDep) -> GoalPublic:
    return GoalPublic.model_validate(service.get_goal(session, goal_id))


@router.get("/{goal_id}/image.png", response_class=Response, responses={200: {"content": {"image/png": {}}}})
def goal_image(goal_id: PathId, session: ReadSessionDep) -> Response:
    return Response(service.get_goal(session, goal_id).image_png, media_type="image/png")


@router.get("/{goal_id}/change", response_model=GoalChangePublic, responses=errors(409))
def goal_change(goal_id: PathId, session: ReadSessionDep, lab: LabDep) -> GoalChangePublic:
    """The change cells goal reaching's default phi compares for this goal (measured once, then cached).
    409 when the lab has no robot segmenter yet."""
    change = service.goal_change(lab.data_dir, service.get_goal(session, goal_id))
    return GoalChangePublic(goal_id=goal_id, cells=change.cells, of=change.of, start_seed=change.start_seed,
                            image=f"/api/goals/{goal_id}/change.png")


@router.get("/{goal_id}/change.png", response_class=Response,
            responses={200: {"content": {"image/png": {}}}, **errors(409)})
def goal_change_image(goal_id: PathId, session: ReadSessionDep, lab: LabDep) -> Response:
    """The goal image with the cells of ``/change`` tinted red."""
    return Response(service.goal_change(lab.data_dir, service.get_goal(session, goal_id)).png, media_type="image/png")
