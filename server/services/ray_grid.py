"""A reproduction's exploration cells as Ray tasks: one task per (object, method, seed) run, a bounded number in
flight, each retried from its run's last checkpoint when its worker dies.

A cell's task opens the store by URL (``ALAN_DB_URL``: PostgreSQL on a real cluster, or one SQLite file
that every worker can reach) and explores the run the driver created, exactly as ``alan explore`` would
(``server.services.exploration.explore_run``); checkpoints go under the data directory, which every
worker must see at the same path. A task that dies part-way has stored whole trajectories only (each is
one transaction), so its retry resumes: the store's count is the next index and the checkpoint holds
the networks.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server.services.cluster import RayCluster, capacity, request

log = logging.getLogger("alan.ray_grid")
ATTEMPTS_NAME = "attempts.jsonl"


class CellsFailed(RuntimeError):
    """Raised once a grid's other cells are done when some cells' tasks failed (after Ray's retries)."""


@dataclass(frozen=True)
class Cell:
    """One exploration run of a grid: its name (``cabinet/alan/seed0``) and its id in the store."""

    name: str
    run_id: int


def explore_cell(database_url: str, data_dir: str, run_id: int) -> dict[str, Any]:
    """The body of a cell's Ray task: explore (or resume) run ``run_id`` of the store at ``database_url`` to its
    total; returns the loop's summary and this attempt's wall time. Each attempt first appends a line to
    ``<data_dir>/runs/<run_id>/attempts.jsonl`` (pid, host, trajectories already stored). Torch's threads follow
    ``ALAN_TORCH_THREADS``, which the worker environment sets to one (``server.services.cluster``)."""
    from core.explore.checkpoint import run_dir
    from server.services import exploration
    from storage.db import make_engine, session_factory
    from storage.store import TrajectoryStore

    engine = make_engine(database_url)
    try:
        sessions, store = session_factory(engine), TrajectoryStore(engine)
        record_attempt(run_dir(Path(data_dir), run_id), store.count(run_id))
        config = exploration.stored_config(sessions, run_id)
        started = time.perf_counter()
        summary = exploration.explore_run(sessions, store, Path(data_dir), run_id, config)
        return {"summary": summary, "wall_s": time.perf_counter() - started}
    finally:
        engine.dispose()


def record_attempt(directory: Path, stored: int) -> None:
    """One line per attempt at a cell: which process on which host began it, and with how many trajectories
    stored; a retried cell has two or more."""
    line = {"pid": os.getpid(), "host": socket.gethostname(), "stored": stored, "time": time.time()}
    with open(directory / ATTEMPTS_NAME, "a") as handle:
        handle.write(json.dumps(line) + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def attempts(directory: Path) -> list[dict[str, Any]]:
    """The attempts ``record_attempt`` wrote for a run's directory, oldest first."""
    path = directory / ATTEMPTS_NAME
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def run_cells(cluster: RayCluster, database_url: str, data_dir: Path, cells: Sequence[Cell],
              on_finished: Callable[[Cell, dict[str, Any]], None],
              should_stop: Callable[[], bool] | None = None) -> list[tuple[Cell, BaseException]]:
    """Run each cell as a Ray task (Ray initialised by the caller), at most ``capacity(cluster)`` in flight, as
    Ray's own pattern does: submit until the bound, then ``ray.wait`` for one to finish before the next.
    ``on_finished(cell, result)`` runs on this thread as each finishes. A cell whose task failed (after Ray's
    retries) does not stop the others; the failures are returned. Once ``should_stop()`` the tasks in flight
    are cancelled (each run is left stopped at its last checkpoint) and ``core.types.Cancelled`` raised."""
    import ray

    from core.types import Cancelled

    options: dict[str, Any] = {**request(cluster), "max_retries": cluster.max_retries,
                               "retry_exceptions": _transient_errors()}
    task = ray.remote(**options)(explore_cell)
    bound = capacity(cluster)
    queue, pending = list(cells), dict[Any, Cell]()
    failures: list[tuple[Cell, BaseException]] = []

    def settle(timeout: float | None) -> None:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=timeout)
        for reference in ready:
            cell = pending.pop(reference)
            try:
                result = ray.get(reference)
            except Exception as error:  # the task's own error (RayTaskError) or its worker's loss
                log.error("cell %s failed: %s", cell.name, error)
                failures.append((cell, error))
                continue
            on_finished(cell, result)

    while queue or pending:
        if should_stop is not None and should_stop():
            for reference in pending:
                ray.cancel(reference)
            raise Cancelled(f"reproduction stopped with {len(pending)} cells in flight")
        while queue and len(pending) < bound:
            cell = queue.pop(0)
            pending[task.options(name=f"explore {cell.name}").remote(database_url, str(data_dir), cell.run_id)] = cell
        settle(timeout=1.0)
    return failures


def _transient_errors() -> list[type[BaseException]]:
    """Application errors worth a retry: the store briefly unreachable or locked (the task resumes from the
    run's checkpoint); any other error is a bug that a retry would only repeat."""
    import sqlalchemy.exc

    return [sqlalchemy.exc.OperationalError]
