"""Exploring a stored run: Algorithm 1 (``core.explore.run_exploration``) with the run's status, progress,
metrics and checkpoints kept in the lab's database. The CLI, the explore job and reproductions call it.

core.explore is imported where it is used: it brings torch and MuJoCo, which the app does not load until
a job needs them.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sqlalchemy.orm import Session, sessionmaker

from core.types import Cancelled, ProgressCallback
from storage import crud
from storage.models import Run
from storage.store import TrajectoryStore

if TYPE_CHECKING:
    from core.explore import ExploreConfig
    from server.services.fleet import Fleet

log = logging.getLogger("alan.exploration")


def stored_config(sessions: sessionmaker[Session], run_id: int) -> ExploreConfig:
    """The exploration config the run was created with."""
    from core.explore import ExploreConfig

    with sessions() as session:
        return ExploreConfig.from_dict(session.get_one(Run, run_id).config)


def explore_run(
    sessions: sessionmaker[Session],
    store: TrajectoryStore,
    data_dir: Path,
    run_id: int,
    config: ExploreConfig,
    *,
    progress: ProgressCallback | None = None,
    should_stop: Callable[[], bool] | None = None,
    env: Any | None = None,
    track_status: bool = True,
    record_checkpoints: bool = False,
    fleet: Fleet | None = None,
    own_process: bool = False,
) -> dict[str, Any]:
    """Explore (or resume) run ``run_id`` of the store to ``config``'s total; returns the loop's summary.

    Every finite metric lands in the Metric table. With ``track_status`` (not for a job, whose ledger
    does it) the run reads "running", then "finished", "stopped" (``Cancelled`` or Ctrl-C) or "failed",
    and its progress follows the trajectories stored; ``record_checkpoints`` adds a Checkpoint row per
    saved step. ``progress`` gets the loop's own events. With ``fleet`` the run is sampled by that many Ray
    actors feeding one trainer here (``server.services.fleet``); a fleet explores a new run only. With
    ``own_process`` the loop runs in a spawned process that writes through ``store``
    (``server.services.explore_process``; not with ``env`` or ``fleet``).
    """
    from core.explore import run_exploration

    emit = progress or (lambda event: None)

    def on_event(event: dict[str, Any]) -> None:
        kind = event.get("kind")
        if track_status and kind == "trajectory":
            with sessions() as session:
                crud.update_run(session, run_id, progress=event["done"] / event["total"])
        elif record_checkpoints and kind == "checkpoint":
            record_checkpoint(sessions, run_id, event)
        emit(event)

    def metrics(step: int, values: dict[str, float]) -> None:
        with sessions() as session:
            crud.log_metrics(session, run_id, step, finite_metrics(run_id, step, values))

    def explore() -> dict[str, Any]:
        if own_process:
            from server.services.explore_process import explore_in_process

            assert env is None and fleet is None, "a run in its own process builds its own kitchen and samples itself"
            url = store.engine.url.render_as_string(hide_password=False)
            return explore_in_process(url, data_dir, run_id, config, store, progress=on_event,
                                      should_stop=should_stop or (lambda: False), metrics=metrics)
        if fleet is None:
            return run_exploration(config, store, run_id, data_dir=data_dir, progress=on_event,
                                   should_stop=should_stop, metrics=metrics, env=env)
        from server.services.fleet import explore_fleet

        url = store.engine.url.render_as_string(hide_password=False)
        return explore_fleet(fleet, url, data_dir, run_id, config, store, progress=on_event, should_stop=should_stop,
                             metrics=metrics)

    if not track_status:
        return explore()
    with sessions() as session:
        crud.update_run(session, run_id, status="running")
    try:
        summary = explore()
    except (Cancelled, KeyboardInterrupt):
        with sessions() as session:
            crud.update_run(session, run_id, status="stopped")
        raise
    except BaseException as error:
        with sessions() as session:
            crud.update_run(session, run_id, status="failed", error=repr(error))
        raise
    with sessions() as session:
        crud.update_run(session, run_id, status="finished", progress=1.0)
    return summary


def finite_metrics(run_id: int, step: int, values: dict[str, float]) -> dict[str, float]:
    """The numbers the Metric table can hold: a diverged (NaN or infinite) loss must not end the run (it
    still shows in the progress events), so it is left out, with a warning."""
    finite = {name: value for name, value in values.items() if math.isfinite(value)}
    if len(finite) < len(values):
        log.warning("run %s step %s: not storing non-finite metrics %s", run_id, step, sorted(set(values) - set(finite)))
    return finite


def record_checkpoint(sessions: sessionmaker[Session], run_id: int, event: dict[str, Any]) -> None:
    """One Checkpoint row per step: the checkpoint file is rewritten in place, a repeat at a step adds nothing."""
    with sessions() as session:
        latest = crud.latest_checkpoint(session, run_id)
        if latest is None or latest.step < event["step"]:
            crud.add_checkpoint(session, run_id, event["step"], event["path"], event["metrics"])
