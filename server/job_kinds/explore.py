"""The "explore" job kind: one exploration run (Algorithm 1) into the trajectory store, resumable; with ``robots`` a
sampling fleet on the lab's Ray cluster (``ALAN_RAY_ADDRESS``)."""

from __future__ import annotations

from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind
from server.services import exploration


def run_explore(context: JobContext) -> dict[str, Any]:
    """Run (or continue, from the run's last checkpoint) the exploration the run's config describes, in a process
    of its own unless the lab's settings say otherwise (``ALAN_JOB_PROCESSES``); the job's ledger keeps the
    run's status and progress."""
    assert context.run_id is not None, "an exploration job belongs to a run"
    lab = context.lab
    config = exploration.stored_config(lab.read_sessions, context.run_id)
    fleet = None
    if context.params.get("robots"):
        from server.services.cluster import RayCluster
        from server.services.fleet import Fleet

        assert lab.settings.ray_address is not None, "the API refuses a fleet on a lab without a Ray cluster"
        fleet = Fleet(RayCluster(address=lab.settings.ray_address), int(context.params["robots"]))
    summary = exploration.explore_run(lab.sessions, lab.store, lab.data_dir, context.run_id, config,
                                      progress=context.progress, should_stop=context.should_stop, track_status=False,
                                      fleet=fleet, own_process=lab.settings.job_processes and fleet is None)
    return jsonable(summary)


EXPLORE = JobKind(
    name="explore",
    function=run_explore,
    description="an exploration run: random trajectories, then the method's explored ones (by a fleet with robots)",
    owns_run=True,
)
