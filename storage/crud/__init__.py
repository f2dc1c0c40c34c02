"""The crud layer: explicit-session functions over the models; each write commits its own short transaction.

Pass a session from ``storage.db.session_factory``; objects stay usable after the commit.
"""

from storage.crud.agreement import AgreementStats, agreement_stats, human_verdicts, success_curve
from storage.crud.goals import (
    add_goal_trial,
    create_goal,
    delete_goal,
    get_goal,
    list_goal_trials,
    list_goals,
    update_goal_trial,
)
from storage.crud.jobs import create_job, get_job, heartbeat, interrupt_live_jobs, list_jobs, update_job
from storage.crud.labels import (
    current_labels,
    delete_label,
    get_label,
    label_history,
    run_labels,
    set_label,
)
from storage.crud.operators import (
    create_operator,
    delete_operator,
    get_operator,
    hash_token,
    list_operators,
    new_token,
    operator_by_token,
    rotate_token,
)
from storage.crud.runs import create_run, delete_run, get_run, interrupt_running_runs, list_runs, update_run
from storage.crud.training import (
    add_checkpoint,
    append_metrics,
    latest_checkpoint,
    list_checkpoints,
    log_metrics,
    metric_names,
    metric_series,
    metric_series_many,
)
from storage.crud.trajectories import (
    TrajectoryFilter,
    count_trajectories,
    get_trajectory,
    get_trajectory_by_index,
    list_trajectories,
    list_trajectory_summaries,
)

__all__ = [
    "AgreementStats",
    "TrajectoryFilter",
    "add_checkpoint",
    "add_goal_trial",
    "agreement_stats",
    "append_metrics",
    "count_trajectories",
    "create_goal",
    "create_job",
    "create_operator",
    "create_run",
    "current_labels",
    "delete_goal",
    "delete_label",
    "delete_operator",
    "delete_run",
    "get_goal",
    "get_job",
    "get_label",
    "get_operator",
    "get_run",
    "get_trajectory",
    "get_trajectory_by_index",
    "hash_token",
    "heartbeat",
    "human_verdicts",
    "interrupt_live_jobs",
    "interrupt_running_runs",
    "label_history",
    "latest_checkpoint",
    "list_checkpoints",
    "list_goal_trials",
    "list_goals",
    "list_jobs",
    "list_operators",
    "list_runs",
    "list_trajectories",
    "list_trajectory_summaries",
    "log_metrics",
    "metric_names",
    "metric_series",
    "metric_series_many",
    "new_token",
    "operator_by_token",
    "rotate_token",
    "run_labels",
    "set_label",
    "success_curve",
    "update_goal_trial",
    "update_job",
    "update_run",
]
