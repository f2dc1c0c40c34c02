"""``/api/exports``: start an export of runs as a LeRobotDataset v3.0 (a job), and download its archive."""

from __future__ import annotations

from fastapi import APIRouter, status
from fastapi.responses import FileResponse

from server.api.errors import errors
from server.api.params import PathId
from server.deps import LabDep, OperatorDep, ReadSessionDep
from server.errors import NotFound
from server.schemas import ExportCreate, JobPublic
from server.services.export import archive_of, snapshot
from storage import crud

router = APIRouter(prefix="/exports", tags=["exports"])


@router.post("", response_model=JobPublic, status_code=status.HTTP_202_ACCEPTED, responses=errors(404))
def start_export(body: ExportCreate, session: ReadSessionDep, lab: LabDep, operator: OperatorDep) -> JobPublic:
    """Queue an "export_lerobot" job; its progress streams on ``/api/jobs/events``. 404 for an unknown run,
    422 for repeated ids, a goal-reaching run, runs of different image sizes or nothing stored yet."""
    snapshot(session, body.runs)
    session.rollback()
    job_id = lab.jobs.submit("export_lerobot", body.model_dump(exclude_none=True), operator=operator.name)
    with lab.read_sessions() as reader:
        job = crud.get_job(reader, job_id)
        assert job is not None
        return JobPublic.model_validate(job)


@router.get("/{job_id}/archive", response_class=FileResponse,
            responses={200: {"content": {"application/x-tar": {}}}, **errors(409)})
def download_archive(job_id: PathId, session: ReadSessionDep, lab: LabDep, operator: OperatorDep) -> FileResponse:
    """The finished export's dataset as a tar (every member under ``<name>/``). 404 for no such export,
    409 while it is still running or when it failed."""
    job = crud.get_job(session, job_id)
    if job is None:
        raise NotFound(f"no job with id {job_id}")
    path = archive_of(lab.data_dir, job.id, job.kind, job.status.value, job.result)
    return FileResponse(path, media_type="application/x-tar", filename=path.name)
