"""The "reproduce" job kind: ``alan reproduce`` from the dashboard, writing under the data directory's ``reproductions/``;
with ``ray`` its explorations run on the lab's Ray cluster (``ALAN_RAY_ADDRESS``)."""

from __future__ import annotations

from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind
from server.services.reproduce import job_cluster, reproduction_plan, run_reproduction
from server.settings import Settings


def check_reproduce_params(params: dict[str, Any], settings: Settings) -> None:
    """The API's check before queueing, so bad parameters get a 422 rather than a failed job."""
    reproduction_plan(params)
    job_cluster(params, settings.ray_address)


def run_reproduce_job(context: JobContext) -> dict[str, Any]:
    """Explore, reach and report (``server.services.reproduce.run_reproduction``); the folder is
    ``<data_dir>/reproductions/<name>``, so a job started again with the same name continues the earlier one."""
    config, name = reproduction_plan(context.params)
    lab = context.lab
    summary = run_reproduction(lab.engine, lab.data_dir, config, lab.data_dir / "reproductions" / name,
                               progress=context.progress, should_stop=context.should_stop,
                               cluster=job_cluster(context.params, lab.settings.ray_address),
                               operator=context.operator)
    return jsonable(summary)


REPRODUCE = JobKind(
    name="reproduce",
    function=run_reproduce_job,
    description="explore every object x method x seed, reach the goals, write the figure and the goal table",
    check_params=check_reproduce_params,
)
