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
PAIR_ORDER = ("alan", "lexa", "ec", "awr", "random")


def chosen_runs(session: Session, run_ids: Sequence[int]) -> list[Run]:
    """The runs ``run_ids`` in id order; without them every exploration run (the companion runs of goal-reaching
    trials left out)."""
    query = sa.select(Run).order_by(Run.id)
    if run_ids:
        query = query.where(Run.id.in_(run_ids))
    return [run for run in session.scalars(query).all() if run_ids or not is_reach_run(run)]


def success_curves(session: Session, run_ids: Sequence[int], source: Source) -> tuple[list[dict], list[dict]]:
    """Cumulative coincidental successes against stored trajectories, per run and averaged per method.

    ``cumulative[i]`` is the number of successes among the run's first i + 1 trajectories. By
    ``source="human"`` the majority of the labels decides and an unlabelled trajectory counts as no
    success (``storage.crud.success_curve``). Method curves average the runs
    of one (method, kitchen, target) over the length all of them reached. Without ``run_ids`` every
    exploration run is included (the companion runs of goal-reaching trials are not).
    """
    run_curves: list[dict[str, Any]] = [
        {
            "run_id": run.id,
            "method": run.method,
            "kitchen": run.kitchen,
            "target": run.target,
            "cumulative": crud.success_curve(session, run.id, source),
        }
        for run in chosen_runs(session, run_ids)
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


def paired_comparisons(session: Session, run_ids: Sequence[int], source: Source) -> list[dict[str, Any]]:
    """Per preset, object and pair of methods, their runs paired by seed (docs/science.md §40): on each seed both ran,
    the successes among the first ``explored`` explored trajectories of each (the shorter run's count, so a run
    still going is compared at the length both reached; the random phase is left out), their differences' mean,
    and the exact one-sided sign-flip p-value each way (``core.reproduce.stats.sign_flip_p``). Where a method has
    several runs of one seed, its latest is used. ALAN comes first in a pair, then the others in the paper's order.
    Without ``run_ids``, every exploration run."""
    from core.reproduce.report import _rank
    from core.reproduce.stats import paired_test
    from storage.models import Trajectory

    runs = chosen_runs(session, run_ids)
    latest: dict[tuple[str, str, str], dict[str, dict[int, Run]]] = defaultdict(lambda: defaultdict(dict))
    for run in runs:  # in id order, so a seed's last run stays; runs of different presets never pair
        latest[(run.preset, run.kitchen, run.target)][run.method][run.seed] = run
    verdicts: dict[int, list[bool]] = {}

    def explored(run: Run) -> list[bool]:
        if run.id not in verdicts:
            rows = session.execute(sa.select(Trajectory.id, Trajectory.success).where(
                Trajectory.run_id == run.id, Trajectory.phase == "explore").order_by(Trajectory.index)).all()
            human = crud.human_verdicts(session, run.id) if source == "human" else {}
            verdicts[run.id] = [human.get(tid, False) if source == "human" else bool(success) for tid, success in rows]
        return verdicts[run.id]

    out = []
    for (preset, kitchen, target), by_method in sorted(latest.items()):
        methods = sorted(by_method, key=lambda name: (_rank(name, PAIR_ORDER), name))
        for position, method in enumerate(methods):
            for against in methods[position + 1:]:
                seeds = []
                for seed in sorted(set(by_method[method]) & set(by_method[against])):
                    one, other = by_method[method][seed], by_method[against][seed]
                    length = min(len(explored(one)), len(explored(other)))
                    if length == 0:
                        continue
                    seeds.append({"seed": seed, "run_id": one.id, "against_run_id": other.id, "explored": length,
                                  "successes": sum(explored(one)[:length]),
                                  "against_successes": sum(explored(other)[:length])})
                if not seeds:
                    continue
                test = paired_test([entry["successes"] - entry["against_successes"] for entry in seeds])
                out.append({"preset": preset, "kitchen": kitchen, "target": target, "method": method, "against": against,
                            "seeds": seeds, "mean_difference": test.mean, "p_method_above": test.p_above,
                            "p_against_above": test.p_below})
    return out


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
