"""The "reach" job kind: zero-shot goal reaching for one goal with one run's exploration data."""

from __future__ import annotations

from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind
from storage.models import Goal


def run_reach_job(context: JobContext) -> dict[str, Any]:
    """kNN retrieval then CEM refinement (core.goals.run_reach); each trial lands as a GoalTrial row."""
    from core.goals import ReachConfig, load_run_context, run_reach
    from server.cli.reach import StoreTrialSink, goal_spec_from_row

    assert context.run_id is not None, "a reach job belongs to the run whose data it uses"
    params = context.params
    with context.lab.read_sessions() as session:
        goal = goal_spec_from_row(session.get_one(Goal, params["goal_id"]))
    config = ReachConfig(
        top_trajectories=params["top_trajectories"], executions=params["executions"], seed=params["seed"]
    )
    run = load_run_context(context.run_id, context.lab.store)
    context.check_stop()
    summary = run_reach(
        goal,
        run,
        StoreTrialSink(context.lab.engine),
        config=config,
        progress=context.progress,
        should_stop=context.should_stop,
    )
    return jsonable(summary)


REACH = JobKind(name="reach", function=run_reach_job, description="reach a goal image zero-shot from a run's data")
