"""The "explore" job kind: one exploration run (Algorithm 1) into the trajectory store, resumable."""

from __future__ import annotations

import logging
import math
from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind
from storage import crud
from storage.models import Run

log = logging.getLogger("alan.jobs.explore")


def run_explore(context: JobContext) -> dict[str, Any]:
    """Run (or continue, from the run's last checkpoint) the exploration the run's config describes."""
    from core.explore import ExploreConfig, run_exploration

    assert context.run_id is not None, "an exploration job belongs to a run"
    with context.lab.read_sessions() as session:
        config = ExploreConfig.from_dict(session.get_one(Run, context.run_id).config)
    run_id = context.run_id

    def record_metrics(step: int, values: dict[str, float]) -> None:
        # SQLite stores NaN as NULL, which the Metric table refuses; a diverged loss must not end the run
        # (it still shows in the progress events), so only the numbers are kept.
        finite = {name: value for name, value in values.items() if not math.isnan(value)}
        if len(finite) < len(values):
            log.warning("run %s step %s: not storing NaN metrics %s", run_id, step, sorted(set(values) - set(finite)))
        with context.lab.sessions() as session:
            crud.log_metrics(session, run_id, step, finite)

    summary = run_exploration(
        config,
        context.lab.store,
        run_id,
        data_dir=context.lab.data_dir,
        progress=context.progress,
        should_stop=context.should_stop,
        metrics=record_metrics,
    )
    return jsonable(summary)


EXPLORE = JobKind(
    name="explore",
    function=run_explore,
    description="an exploration run: random trajectories, then the method's explored ones",
    owns_run=True,
)
