"""``/api/jobs``: list, get, start a standalone job, cancel, and the Server-Sent Events stream of progress."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header, Query, Request, status
from fastapi.responses import StreamingResponse

from server.api.errors import errors
from server.api.params import MAX_ID, PathId, QueryId
from server.deps import LabDep, OperatorDep, ReadSessionDep
from server.errors import Conflict, NotFound, Unprocessable
from server.events import Event
from server.jobs import JOB_KINDS, TERMINAL
from server.schemas import JobCreate, JobPublic, StatusName
from storage import crud
from storage.models import Job, Status

router = APIRouter(prefix="/jobs", tags=["jobs"])


def _get_job(session, job_id: int) -> Job:
    job = crud.get_job(session, job_id)
    if job is None:
        raise NotFound(f"no job with id {job_id}")
    return job


@router.get("", response_model=list[JobPublic])
def list_jobs(
    session: ReadSessionDep,
    status: StatusName | None = None,
    kind: str | None = Query(default=None, max_length=32),
    run_id: QueryId = None,
    limit: int = Query(default=100, ge=1, le=1000),
) -> list[JobPublic]:
    """Newest first."""
    jobs = crud.list_jobs(session, status=Status(status) if status else None, kind=kind, run_id=run_id, limit=limit)
    return [JobPublic.model_validate(job) for job in jobs]


@router.post("", response_model=JobPublic, status_code=status.HTTP_202_ACCEPTED)
def start_job(body: JobCreate, lab: LabDep, operator: OperatorDep) -> JobPublic:
    """A job that belongs to no run (segmenter training, a reproduction); runs and goal reaching have
    their own routes. 422 for parameters the job kind refuses."""
    params = body.params.model_dump(exclude_none=True)
    check = JOB_KINDS[body.kind].check_params
    if check is not None:
        try:
            check(params, lab.settings)
        except ValueError as error:
            raise Unprocessable(str(error)) from error
    job_id = lab.jobs.submit(body.kind, params, operator=operator.name)
    with lab.read_sessions() as session:
        return JobPublic.model_validate(_get_job(session, job_id))


@router.get("/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}, **errors(404)})
async def events(
    request: Request,
    lab: LabDep,
    operator: OperatorDep,
    job_id: int | None = Query(
        default=None, ge=0, le=MAX_ID, description="only this job's events; the stream ends when it does"
    ),
    last_event_id: Annotated[str | None, Header(
        alias="Last-Event-ID", pattern=r"^[0-9]{1,18}$",
        description="the `id:` of the last event received, as the stream sent it (what EventSource sends back)",
    )] = None,
) -> StreamingResponse:
    """Progress and job state changes as Server-Sent Events (``event: progress`` / ``event: job``;
    ``event: dropped`` tells a client that fell too far behind how many events it lost).

    Reconnecting with ``Last-Event-ID`` replays what the server still remembers after that id.
    With ``job_id`` the stream closes after that job's final state.
    """
    # Subscribe before reading the job's state, so that no state change falls between the two.
    after = int(last_event_id) if last_event_id is not None else (0 if job_id else None)
    subscription, backlog = lab.bus.subscribe(after=after)
    final: dict | None = None
    if job_id is not None:
        try:
            with lab.read_sessions() as session:
                job = _get_job(session, job_id)
                if job.status in TERMINAL:
                    final = {"job_id": job.id, "kind": job.kind, "run_id": job.run_id, "status": job.status.value,
                             "error": job.error}
        except NotFound:
            lab.bus.unsubscribe(subscription)
            raise

    def wanted(event: Event) -> bool:
        return job_id is None or event.data.get("job_id") == job_id

    def ends(event: Event) -> bool:
        return job_id is not None and event.kind == "job" and event.data.get("status") in TERMINAL

    async def stream() -> AsyncIterator[str]:
        try:
            yield ": connected\n\n"
            for past in backlog:
                if wanted(past):
                    yield past.to_sse()
                    if ends(past):
                        return
            if final is not None:
                # Ended before the bus remembers (an earlier server process, or history rolled over).
                yield f"event: job\ndata: {json.dumps(final)}\n\n"
                return
            reported = 0
            while not await request.is_disconnected():
                event = await subscription.get(timeout=lab.settings.keepalive_seconds)
                if subscription.dropped > reported:
                    # This client fell behind and lost events; it should re-read the state it shows.
                    yield f"event: dropped\ndata: {json.dumps({'count': subscription.dropped - reported})}\n\n"
                    reported = subscription.dropped
                if event is None:
                    yield ": keep-alive\n\n"
                    continue
                if wanted(event):
                    yield event.to_sse()
                    if ends(event):
                        return
        finally:
            lab.bus.unsubscribe(subscription)

    return StreamingResponse(
        stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    )


@router.get("/{job_id}", response_model=JobPublic)
def get_job(job_id: PathId, session: ReadSessionDep) -> JobPublic:
    return JobPublic.model_validate(_get_job(session, job_id))


@router.post("/{job_id}/cancel", response_model=JobPublic, status_code=status.HTTP_202_ACCEPTED, responses=errors(409))
def cancel_job(job_id: PathId, session: ReadSessionDep, lab: LabDep, operator: OperatorDep) -> JobPublic:
    """Ask a live job to stop at its next safe point; 409 when it already ended."""
    job = _get_job(session, job_id)
    if job.status in TERMINAL or not lab.jobs.cancel(job_id):
        raise Conflict(f"job {job_id} is {job.status.value}; only live jobs can be cancelled")
    return JobPublic.model_validate(job)
