"""The figures of the paper from the tables: cumulative coincidental successes and the goal-reaching table."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import sqlalchemy as sa
from sqlalchemy.orm import Session

from server.services.runs import is_reach_run
from storage import crud
from storage.models import Goal, GoalTrial, Run

Source = Literal["oracle", "human"]


def success_curves(session: Session, run_ids: Sequence[int], source: Source) -> tuple[list[dict], list[dict]]:
    """Cumulative coincidental successes against stored trajectories, per run and averaged per method.

    ``cumulative[i]`` is the number of successes among the run's first i + 1 trajectories. By
    ``source="human"`` the majority of the labels decides and an unlabelled trajectory counts as no
    success (``storage.crud.success_curve``). Method curves average the runs
    of one (method, kitchen, target) over the length all of them reached. Without ``run_ids`` every
    exploration run is included (the companion runs of goal-reaching trials are not).
    """
    query = sa.select(Run).order_by(Run.id)
    if run_ids:
        query = query.where(Run.id.in_(run_ids))
    run_curves: list[dict[str, Any]] = [
        {
            "run_id": run.id,
            "method": run.method,
            "kitchen": run.kitchen,
            "target": run.target,
            "cumulative": crud.success_curve(session, run.id, source),
        }
        for run in session.scalars(query).all()
        if run_ids or not is_reach_run(run)
    ]
    groups: dict[tuple[str, str, str], list[list[int]]] = defaultdict(list)
    for curve in run_curves:
        groups[(curve["method"], curve["kitchen"], curve["target"])].append(curve["cumulative"])
    method_curves = []
    for (method, kitchen, target), curves in sorted(groups.items()):
        length = min(len(curve) for curve in curves)
        mean = np.mean([curve[:length] for curve in curves], axis=0).tolist() if length else []
        method_curves.append({"method": method, "kitchen": kitchen, "target": target, "runs": len(curves), "mean": mean})
    return run_curves, method_curves


def run_metrics(session: Session, run_id: int, prefix: str | None) -> list[tuple[str, int, float]]:
    """(name, step, value) of the run's series whose name starts with ``prefix``, by name then step."""
    names = [name for name in crud.metric_names(session, run_id) if not prefix or name.startswith(prefix)]
    return [
        (name, step, value) for name in names for step, value, _ in crud.metric_series(session, run_id, name)
    ]


def reach_table(session: Session, source: Source) -> list[dict]:
    """Success rate of goal-reaching trials per (method, kitchen, target); trials without a verdict
    from ``source`` are left out."""
    verdict = GoalTrial.oracle_success if source == "oracle" else GoalTrial.human_success
    rows = session.execute(
        sa.select(Run.method, Goal.kitchen, Goal.target, verdict)
        .join(Run, Run.id == GoalTrial.run_id)
        .join(Goal, Goal.id == GoalTrial.goal_id)
        .where(verdict.is_not(None))
    ).all()
    cells: dict[tuple[str, str, str], list[bool]] = defaultdict(list)
    for method, kitchen, target, success in rows:
        cells[(method, kitchen, target)].append(bool(success))
    return [
        {
            "method": method,
            "kitchen": kitchen,
            "target": target,
            "trials": len(results),
            "successes": sum(results),
            "success_rate": sum(results) / len(results),
        }
        for (method, kitchen, target), results in sorted(cells.items())
    ]
