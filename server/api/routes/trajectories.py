"""``/api/trajectories``: list with filters, get, frames as PNG, re-rendered frames, animations, change images,
overlays and heat maps."""

from __future__ import annotations

import io
from typing import Literal

import numpy as np
from fastapi import APIRouter, Query, Response
from PIL import Image

from server import media
from server.api.params import MAX_ID, Fps, PathId, QueryId, Step
from server.deps import LabDep, OperatorDep, ReadSessionDep, StoreDep
from server.errors import NotFound
from server.schemas import LabelPublic, Method, Phase, TrajectoryDetail, TrajectoryPage, TrajectoryPublic
from server.services import trajectories as service
from storage import crud

router = APIRouter(prefix="/trajectories", tags=["trajectories"])
PNG = {"content": {"image/png": {}}, "description": "a PNG image"}
RenderSize = Query(default=384, ge=64, le=768, description="pixels a side")
Camera = Query(default=None, max_length=32, description="one of the kitchen's cameras; the policy camera by default")


@router.get("", response_model=TrajectoryPage)
def list_trajectories(
    session: ReadSessionDep,
    operator: OperatorDep,
    run_id: QueryId = None,
    method: Method | None = None,
    phase: Phase | None = None,
    labelled: bool | None = Query(default=None, description="by the calling operator"),
    success: bool | None = Query(default=None, description="the oracle's verdict"),
    order: Literal["index", "change", "newest"] = "index",
    limit: int = Query(default=100, ge=1, le=1000),
    offset: int = Query(default=0, ge=0, le=MAX_ID),
) -> TrajectoryPage:
    """Trajectory metadata, by run and index (or by total change, or newest first)."""
    labeller = operator.name
    where = crud.TrajectoryFilter(
        run_id=run_id, method=method, phase=phase, labelled=labelled, labeller=labeller, success=success
    )
    rows = crud.list_trajectories(session, where, order=order, offset=offset, limit=limit)
    total = crud.count_trajectories(session, where)
    ids = [row.id for row in rows]
    methods = service.methods_of(session, [row.run_id for row in rows])
    counts = service.label_counts(session, ids)
    mine = service.labels_of(session, ids, labeller)
    items = [
        TrajectoryPublic.model_validate(row).model_copy(
            update={
                "method": methods.get(row.run_id, ""),
                "labels": counts.get(row.id, 0),
                "my_label": LabelPublic.model_validate(mine[row.id]) if row.id in mine else None,
            }
        )
        for row in rows
    ]
    return TrajectoryPage(items=items, total=total, limit=limit, offset=offset)


@router.get("/{trajectory_id}", response_model=TrajectoryDetail)
def get_trajectory(
    trajectory_id: PathId, session: ReadSessionDep, store: StoreDep, operator: OperatorDep
) -> TrajectoryDetail:
    row = service.get_trajectory(session, trajectory_id)
    record = store.get(trajectory_id)
    labels = [LabelPublic.model_validate(label) for label in crud.current_labels(session, trajectory_id)]
    mine = next((label for label in labels if label.labeller == operator.name), None)
    predicted = record.predicted_reward
    return TrajectoryDetail(
        **TrajectoryPublic.model_validate(row).model_dump(exclude={"method", "labels", "my_label"}),
        method=row.run.method,
        labels=len(labels),
        my_label=mine,
        all_labels=labels,
        events=row.events,
        info=row.info,
        change_sum=[float(value) for value in record.change_sum],
        predicted_reward=None if predicted is None else [float(value) for value in predicted],
    )


def _frame_index(session, trajectory_id: int, t: int) -> None:
    row = service.get_trajectory(session, trajectory_id)
    if not 0 <= t <= row.length:
        raise NotFound(f"trajectory {trajectory_id} has frames 0..{row.length}, not {t}")


@router.get("/{trajectory_id}/frames/{t}.png", response_class=Response, responses={200: PNG})
def frame_png(trajectory_id: PathId, t: Step, session: ReadSessionDep, store: StoreDep) -> Response:
    """Observation x_t, as stored."""
    _frame_index(session, trajectory_id, t)
    return Response(store.frame_png(trajectory_id, t), media_type="image/png")


@router.get("/{trajectory_id}/change/{t}.png", response_class=Response, responses={200: PNG})
def change_png(trajectory_id: PathId, t: Step, session: ReadSessionDep, store: StoreDep) -> Response:
    """The change image c_t = f_c(x_t, x_0), upscaled to the frame size."""
    _frame_index(session, trajectory_id, t)
    record = store.get(trajectory_id)
    return Response(media.change_png(record.change[t], record.frames.shape[1]), media_type="image/png")


@router.get("/{trajectory_id}/change/{t}/overlay.png", response_class=Response, responses={200: PNG})
def overlay_png(trajectory_id: PathId, t: Step, session: ReadSessionDep, store: StoreDep) -> Response:
    """Frame x_t with its change image c_t drawn over it."""
    from core.change import change_overlay_png

    _frame_index(session, trajectory_id, t)
    record = store.get(trajectory_id)
    return Response(change_overlay_png(record.frames[t], record.change[t]), media_type="image/png")


@router.get("/{trajectory_id}/render/{t}.png", response_class=Response, responses={200: PNG})
def render_png(trajectory_id: PathId, t: Step, session: ReadSessionDep, lab: LabDep,
               size: int = RenderSize, camera: str | None = Camera) -> Response:
    """Step t re-rendered from the stored arm joints and object states, at ``size`` pixels, for people
    (the stored frame is the policy's 128² image); rendered once, then served from the disk cache."""
    row = service.get_trajectory(session, trajectory_id)
    if not 0 <= t <= row.length:
        raise NotFound(f"trajectory {trajectory_id} has frames 0..{row.length}, not {t}")
    kitchen = row.run.kitchen
    session.rollback()
    png = lab.renders.png(trajectory_id, kitchen, lab.store.get(trajectory_id), t, size, camera)
    return Response(png, media_type="image/png", headers={"Cache-Control": "private, max-age=86400"})


@router.get("/{trajectory_id}/change/{t}/heat.png", response_class=Response, responses={200: PNG})
def heat_png(trajectory_id: PathId, t: Step, session: ReadSessionDep, lab: LabDep, size: int = RenderSize) -> Response:
    """The change image c_t as a heat map blended over step t re-rendered from the policy camera (whose
    view c_t is computed in) at ``size`` pixels."""
    row = service.get_trajectory(session, trajectory_id)
    if not 0 <= t <= row.length:
        raise NotFound(f"trajectory {trajectory_id} has frames 0..{row.length}, not {t}")
    kitchen = row.run.kitchen
    session.rollback()
    record = lab.store.get(trajectory_id)
    frame = np.asarray(Image.open(io.BytesIO(lab.renders.png(trajectory_id, kitchen, record, t, size, None))).convert("RGB"))
    return Response(media.png_bytes(media.change_heat(frame, record.change[t])), media_type="image/png")


@router.get(
    "/{trajectory_id}/animation.gif", response_class=Response, responses={200: {"content": {"image/gif": {}}}}
)
def animation_gif(
    trajectory_id: PathId, session: ReadSessionDep, store: StoreDep, fps: Fps = 5.0
) -> Response:
    service.get_trajectory(session, trajectory_id)
    return Response(media.gif_bytes(store.frames(trajectory_id), fps), media_type="image/gif")


@router.get(
    "/{trajectory_id}/animation.mp4", response_class=Response, responses={200: {"content": {"video/mp4": {}}}}
)
def animation_mp4(
    trajectory_id: PathId, session: ReadSessionDep, store: StoreDep, fps: Fps = 5.0
) -> Response:
    service.get_trajectory(session, trajectory_id)
    return Response(media.mp4_bytes(store.frames(trajectory_id), fps), media_type="video/mp4")
