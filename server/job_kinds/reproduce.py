"""The "reproduce" job kind: ``alan reproduce`` from the dashboard, writing under the data directory's ``reproductions/``."""

from __future__ import annotations

import re
from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind

NAME_PATTERN = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def reproduce_config(params: dict[str, Any]) -> Any:
    """A ``core.reproduce.ReproduceConfig`` from job parameters (preset, targets, methods, seeds,
    trajectories, features); ValueError when one is not valid."""
    from core.reproduce import ReproduceConfig

    known = {"preset", "targets", "methods", "seeds", "trajectories", "features", "name"}
    unknown = set(params) - known
    if unknown:
        raise ValueError(f"unknown reproduce parameters {sorted(unknown)}; known: {sorted(known)}")
    defaults = ReproduceConfig()
    try:
        return ReproduceConfig(
            preset=str(params.get("preset", defaults.preset)),
            targets=tuple(params.get("targets", defaults.targets)),
            methods=tuple(params.get("methods", defaults.methods)),
            seeds=int(params.get("seeds", defaults.seeds)),
            trajectories=params.get("trajectories"),
            features=str(params.get("features", defaults.features)),
        )
    except (AssertionError, KeyError, TypeError) as error:
        raise ValueError(f"invalid reproduce parameters: {error}") from error


def reproduction_plan(params: dict[str, Any]) -> tuple[Any, str]:
    """(``ReproduceConfig``, folder name) from job parameters; ValueError when either is not valid.
    ``name`` defaults to the preset."""
    config = reproduce_config(params)
    name = str(params.get("name", config.preset))
    if not NAME_PATTERN.match(name):
        raise ValueError(f"reproduction name {name!r} must match {NAME_PATTERN.pattern}")
    return config, name


def check_reproduce_params(params: dict[str, Any]) -> None:
    """The API's check before queueing, so bad parameters get a 422 rather than a failed job."""
    reproduction_plan(params)


def run_reproduce_job(context: JobContext) -> dict[str, Any]:
    """Explore, reach and report (``server.cli.reproduce.run_reproduction``); the folder is
    ``<data_dir>/reproductions/<name>``, so a job started again with the same name continues the earlier one."""
    from server.cli.reproduce import run_reproduction

    config, name = reproduction_plan(context.params)
    out_dir = context.lab.data_dir / "reproductions" / name
    summary = run_reproduction(context.lab.engine, context.lab.data_dir, config, out_dir, progress=context.progress,
                               should_stop=context.should_stop)
    return jsonable(summary)


REPRODUCE = JobKind(
    name="reproduce",
    function=run_reproduce_job,
    description="explore every object x method x seed, reach the goals, write the figure and the goal table",
    check_params=check_reproduce_params,
)
