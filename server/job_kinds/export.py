"""The "export_lerobot" job kind: stored runs as a LeRobotDataset v3.0, packed into a tar the dashboard downloads."""

from __future__ import annotations

import shutil
from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind
from server.services.export import archive, export_dir, export_lerobot, export_params
from server.settings import Settings


def check_export_params(params: dict[str, Any], settings: Settings) -> None:
    export_params(params)


def run_export_job(context: JobContext) -> dict[str, Any]:
    """Write the dataset under ``<data_dir>/exports/job-<id>/<name>``, pack it as ``<name>.tar`` beside it
    (``GET /api/exports/<id>/archive`` serves it) and drop the unpacked copy."""
    runs, video, name = export_params(context.params)
    lab = context.lab
    folder = export_dir(lab.data_dir, context.job_id)
    summary = export_lerobot(lab.engine, lab.store, runs, folder / name, video=video, progress=context.progress,
                             should_stop=context.should_stop)
    context.progress({"kind": "status", "message": f"packing {summary['files']} files into {name}.tar"})
    size = archive(folder / name, folder / f"{name}.tar", name)
    shutil.rmtree(folder / name)
    summary.pop("root")
    return jsonable({**summary, "name": name, "archive": (folder / f"{name}.tar").relative_to(lab.data_dir),
                     "archive_bytes": size})


EXPORT_LEROBOT = JobKind(
    name="export_lerobot",
    function=run_export_job,
    description="export runs as a LeRobotDataset v3.0 archive",
    check_params=check_export_params,
)
