"""``/api/goals``: upload an image (multipart) or capture one in the simulator; list; get; the image."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, File, Form, Query, Response, UploadFile, status
from starlette.concurrency import run_in_threadpool

from server.api.params import PathId
from server.deps import LabDep, OperatorDep, ReadSessionDep
from server.errors import Unprocessable
from server.schemas import KITCHEN_TARGETS, GoalCapture, GoalPublic, Kitchen
from server.services import goals as service
from storage import crud

router = APIRouter(prefix="/goals", tags=["goals"])


@router.post("", response_model=GoalPublic, status_code=status.HTTP_201_CREATED)
async def upload_goal(
    lab: LabDep,
    operator: OperatorDep,
    file: Annotated[UploadFile, File(description="PNG, JPEG, WebP or BMP")],
    kitchen: Annotated[Kitchen, Form()],
    target: Annotated[str, Form(max_length=32)],
    name: Annotated[str, Form(max_length=128)] = "",
) -> GoalPublic:
    """Store an operator's goal image, centre-cropped and resized to the policy camera's size.

    413 over the byte or pixel cap, 415 for an unsupported type, 422 for a corrupt image or a target
    the kitchen does not have.
    """
    if target not in KITCHEN_TARGETS[kitchen]:
        raise Unprocessable(f"target {target!r} is not in {kitchen}; choose one of {', '.join(KITCHEN_TARGETS[kitchen])}")
    settings = lab.settings
    data = await service.read_capped(file, settings.max_upload_bytes)
    image = await run_in_threadpool(
        service.decode_goal_upload, data, file.content_type, settings.max_upload_pixels, settings.policy_image_size
    )
    return await run_in_threadpool(_store_goal, lab, kitchen, target, "uploaded", image, name, None, None)


def _store_goal(lab, kitchen, target, source, image, name, object_state, sim_state) -> GoalPublic:
    with lab.sessions() as session:
        goal = crud.create_goal(
            session,
            kitchen=kitchen,
            target=target,
            source=source,
            image_png=service.encode_png(image),
            name=name,
            object_state=object_state,
            sim_state=sim_state,
        )
        return GoalPublic.model_validate(goal)


@router.post("/capture", response_model=GoalPublic, status_code=status.HTTP_201_CREATED)
def capture(body: GoalCapture, lab: LabDep, operator: OperatorDep) -> GoalPublic:
    """Reset the kitchen, let the scripted expert reach the target's goal state, keep that frame."""
    from core.goals import capture_goal

    try:
        captured = capture_goal(body.kitchen, body.target, image_size=lab.settings.policy_image_size, seed=body.seed)
    except RuntimeError as error:
        raise Unprocessable(str(error)) from error
    goal = captured.goal
    object_state = [float(value) for value in np.asarray(goal.object_state).ravel()]
    return _store_goal(
        lab, body.kitchen, body.target, "captured", goal.image, body.name or goal.name, object_state,
        service.array_bytes(captured.sim_state),
    )


@router.get("", response_model=list[GoalPublic])
def list_goals(
    session: ReadSessionDep, kitchen: Kitchen | None = None, target: str | None = Query(default=None, max_length=32)
) -> list[GoalPublic]:
    """Newest first."""
    return [GoalPublic.model_validate(goal) for goal in crud.list_goals(session, kitchen=kitchen, target=target)]


@router.get("/{goal_id}", response_model=GoalPublic)
def get_goal(goal_id: PathId, session: ReadSessionDep) -> GoalPublic:
    return GoalPublic.model_validate(service.get_goal(session, goal_id))


@router.get("/{goal_id}/image.png", response_class=Response, responses={200: {"content": {"image/png": {}}}})
def goal_image(goal_id: PathId, session: ReadSessionDep) -> Response:
    return Response(service.get_goal(session, goal_id).image_png, media_type="image/png")
