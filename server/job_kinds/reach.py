"""The "reach" job kind: zero-shot goal reaching for one goal with one run's exploration data."""

from __future__ import annotations

from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind
from server.services.reach import reach_stored_goal


def run_reach_job(context: JobContext) -> dict[str, Any]:
    """kNN retrieval then CEM refinement over the run's data (``server.services.reach.reach_stored_goal``);
    each trial lands as a GoalTrial row."""
    from core.goals import ReachConfig

    assert context.run_id is not None, "a reach job belongs to the run whose data it uses"
    params = context.params
    config = ReachConfig(
        top_trajectories=params["top_trajectories"],
        executions=params["executions"],
        features=params["features"],
        seed=params["seed"],
    )
    summary = reach_stored_goal(
        context.lab.engine,
        context.lab.data_dir,
        params["goal_id"],
        context.run_id,
        config=config,
        progress=context.progress,
        should_stop=context.should_stop,
        replace=True,
        operator=context.operator,
    )
    return jsonable(summary)


REACH = JobKind(name="reach", function=run_reach_job, description="reach a goal image zero-shot from a run's data")
