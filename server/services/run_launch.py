"""Launching runs: one per (method, seed) built from a preset, each queued for exploration on the lab's workers."""

from __future__ import annotations

from typing import TYPE_CHECKING

from sqlalchemy.orm import Session

from server.errors import Conflict, Unprocessable
from server.jobs import RunBusy
from server.schemas import RunCreate
from server.services.runs import create_run, resolve_config
from storage.models import Run

if TYPE_CHECKING:
    from server.lab import Lab


def create_runs(session: Session, lab: Lab, request: RunCreate, operator: str | None = None) -> list[Run]:
    """One run per (method, seed) of ``request``, configured from its preset and attributed to ``operator``;
    with ``request.start`` each is queued for exploration at once. Unprocessable when a preset cannot be built, Conflict when a
    run is already busy, or when ``request.robots`` asks for a fleet and the lab names no Ray cluster."""
    if request.robots is not None and lab.settings.ray_address is None:
        raise Unprocessable("a fleet needs a Ray cluster: this lab names none (set ALAN_RAY_ADDRESS to the address of "
                            "`ray start --head`)")
    configs = []
    for method, seed in request.pairs():
        try:
            configs.append(resolve_config(request.preset, request.kitchen, request.target, method, seed, request.trajectories))
        except (KeyError, ValueError, AssertionError) as error:
            raise Unprocessable(f"cannot build a {request.preset} config for {method}: {error}") from error
    runs = [create_run(session, config, request.name, operator) for config in configs]
    if request.start:
        for run in runs:
            start_exploration(lab, run.id, robots=request.robots, operator=operator)
    # The job manager wrote the runs' state on its own connection: read them again.
    session.expire_all()
    return [session.get_one(Run, run.id) for run in runs]


def start_exploration(lab: Lab, run_id: int, robots: int | None = None, operator: str | None = None) -> int:
    """Queue the run's exploration job (submitted by ``operator``) and return its id; Conflict if the run already has a live job. With
    ``robots`` the job samples with a fleet of that many robots on the lab's Ray cluster.

    Call with no write transaction open: the job manager writes the job row on its own connection.
    """
    params = {"run_id": run_id} if robots is None else {"run_id": run_id, "robots": robots}
    try:
        return lab.jobs.submit("explore", params, run_id=run_id, operator=operator)
    except RunBusy as error:
        raise Conflict(str(error)) from error
