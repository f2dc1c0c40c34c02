"""docs/science.md §33's decision, made by a command from the development stores: does drawing a quarter of each
training batch from the run's ten newest trajectories (``schedule.recent_fraction = 0.25``,
``recent_trajectories = 10``, the ``recent`` arm) replace uniform replay (``recent_fraction = 0``, ``current``)?

    python -m benchmarks.replay_decision --db data/dev13/*/alan.db data/dev9/*-current/alan.db \\
        data/dev11/*-current/alan.db --runs docs/results/dev_replay_runs.csv --out docs/results/dev_replay_decision.csv

The rule was fixed before the runs (§33) and is written here as it stands there: ``recent`` becomes the default for
every method that trains a world model only if, summed over the development seeds 10 and 11, (a) on the fridge or
on the knife it has at least ``MARGIN`` more oracle successes than ``current`` and no fewer on either seed of that
object, and (b) on each of fridge, knife and cabinet it has no fewer. (a) fails once both of its objects have
failed it for good: an object's four runs finished for its sum, or one seed's two runs finished with a seed lost;
(b) fails once its object's four runs have finished; ``adopt`` needs all twelve. Each run's arm comes from the
config saved with it; the planner must be the default (§24's balanced weights and §31's ``previous`` start are
neither arm). Beside the counts, each run's row carries what §33 reports with the verdict, not in it: the acting
model's predicted ÷ realised change and their Pearson correlation over its explored trajectories
(``benchmarks.prediction_bias``), its grasps (``benchmarks.grasp_funnel``) and its commands
(``benchmarks.action_stats``). As with §24 and §31, each finished run's row is kept in the committed ``--runs``
file and the decision is taken over its rows.
"""

from __future__ import annotations

import math
from typing import Any, cast

import sqlalchemy as sa

from benchmarks.prediction_bias import prediction_rows
from benchmarks.warm_start_decision import COUNTS, FIGURES, development_rows, run_finished
from benchmarks.warm_start_decision import arm_of as planner_arm
from benchmarks.weighting_decision import Decision, conclude, decision_main, tally

RECENT = {"recent_fraction": 0.25, "recent_trajectories": 10}
TARGETS = ("fridge", "knife", "cabinet")
SEEDS = (10, 11)
EXPLORED = 125
MARGIN = 2
BIAS = ("ratio", "pearson")
RUN_COLUMNS = ("target", "arm", "seed", "method", "status", *COUNTS, *FIGURES, *BIAS, "run", "name")
COLUMNS = ("row", "target", "arm", "seeds", *COUNTS, "criterion", "current", "recent", "met")


def arm_of(config: dict[str, Any]) -> str | None:
    """The arm of a run's saved config: ``current`` (uniform replay; stores older than the option have none),
    ``recent`` (§33's setting exactly), or None (another replay setting, or a planner other than the default)."""
    if planner_arm(config) != "current":
        return None
    schedule = (config or {}).get("schedule", {})
    fraction = schedule.get("recent_fraction", 0.0)
    if fraction == 0:
        return "current"
    if fraction == RECENT["recent_fraction"] and schedule.get("recent_trajectories") == RECENT["recent_trajectories"]:
        return "recent"
    return None


def _cell(value: object) -> str:
    number = cast(float, value)
    return "" if math.isnan(number) else f"{number:.3f}"


def _bias(engine: sa.Engine) -> dict[int, dict[str, str]]:
    """Run id -> its predicted ÷ realised change and their Pearson correlation, as CSV cells."""
    return {cast(int, row["run"]): {name: _cell(row[name]) for name in BIAS}
            for row in prediction_rows(engine, finished_only=False)}


def store_rows(engine: sa.Engine) -> list[dict[str, Any]]:
    """One row per run of the store: its arm, status, successes, grasp stages, commands and prediction bias."""
    rows = development_rows(engine, arm_of, _bias)
    for row in rows:  # a run with no prediction recorded yet
        for name in BIAS:
            row.setdefault(name, "")
    return rows


def decide(rows: list[dict[str, Any]]) -> Decision:
    """§33's rule over per-run rows (``store_rows``)."""
    missing, totals = tally(rows, TARGETS, ("current", "recent"), COUNTS, SEEDS, EXPLORED)
    per_seed = {(row["target"], row["arm"], int(row["seed"])): int(row["successes"]) for row in rows}

    def successes(target: str, arm: str, seed: int | None = None) -> int:
        return totals[(target, arm)]["successes"] if seed is None else per_seed.get((target, arm, seed), 0)

    def seed_final(target: str, seed: int) -> bool:
        return all(run_finished(rows, target, arm, seed) for arm in ("current", "recent"))

    # (a) per object: met, and failed for good (no run to come can meet it).
    parts = []
    for target in ("fridge", "knife"):
        summed = successes(target, "recent") - successes(target, "current") >= MARGIN
        lost = [seed for seed in SEEDS if successes(target, "recent", seed) < successes(target, "current", seed)]
        met = summed and not lost
        settled = (not summed and not missing[target]) or any(seed_final(target, seed) for seed in lost)
        parts.append((target, met, not met and settled))
    shown = [(f"a, one part of two: at least {MARGIN} more successes and no fewer on either seed", target,
              successes(target, "current"), successes(target, "recent"), met) for target, met, _ in parts]
    either = (f"a: on the fridge or the knife, at least {MARGIN} more successes and no fewer on either seed",
              "fridge or knife", successes("fridge", "current") + successes("knife", "current"),
              successes("fridge", "recent") + successes("knife", "recent"), any(met for _, met, _ in parts))
    judged = [(either, all(settled for *_, settled in parts)),
              *[(("b: successes not fewer", target, successes(target, "current"), successes(target, "recent"),
                  successes(target, "recent") >= successes(target, "current")), not missing[target])
                for target in TARGETS]]
    decision = conclude([criterion for criterion, _ in judged], missing, totals, "recent",
                        [done for _, done in judged])
    return Decision(decision.verdict, decision.reasons, decision.totals, shown + decision.criteria)


def main(argv: list[str] | None = None) -> int:
    return decision_main(argv, __doc__.split("\n\n")[0], store_rows, decide, COLUMNS, "recent", RUN_COLUMNS,
                         ("seed", *COUNTS))


if __name__ == "__main__":
    raise SystemExit(main())
