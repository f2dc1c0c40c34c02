"""Reproducing the paper's exploration figure (Fig. 7) and goal table (Table I): the plan of runs and the report.

What runs where: ``server.services.reproduce.run_reproduction`` explores and reaches goals through the lab's
store (``alan reproduce`` and the server's "reproduce" job call it); this package holds what needs no
storage: the plan (``ReproduceConfig``, ``RunKey``, the resumable ``Manifest``) and the report built
from plain records (``write_report``: the figure PNG, the goal table in Markdown and CSV, raw CSVs).
"""

from core.reproduce.plan import Manifest, ReproduceConfig, RunKey, kitchen_of
from core.reproduce.report import (
    ExplorationRecord,
    GoalResult,
    GoalTrialRecord,
    RunResult,
    exploration_curves,
    merge_goal_results,
    merge_results,
    write_report,
)

__all__ = [
    "ExplorationRecord",
    "GoalResult",
    "GoalTrialRecord",
    "Manifest",
    "ReproduceConfig",
    "RunKey",
    "RunResult",
    "exploration_curves",
    "kitchen_of",
    "merge_goal_results",
    "merge_results",
    "write_report",
]
