"""docs/science.md §31's decision, made by a command from the development stores: does warm-starting alan's CEM
from its previous plan (``planner.initial_mean = "previous"``, the AWR policy's plan a proposal) replace
restarting it from the AWR policy every step (``"policy"``, the current default)?

    python -m benchmarks.warm_start_decision --db data/dev11/*/alan.db data/dev9/*-current/alan.db \
        --runs docs/results/dev_warm_start_runs.csv --out docs/results/dev_warm_start_decision.csv

The rule was fixed before the runs (§31) and is written here as it stands there: ``previous`` becomes the default
for the methods that start from AWR only if, summed over the development seeds 10 and 11, (a) on the fridge it has
at least ``FRIDGE_MARGIN`` more oracle successes than ``current`` and no fewer on either seed, (b) on the knife it
has no fewer, and (c) on the cabinet it has no fewer. The rule is a conjunction: a failed criterion whose runs
have all finished is ``keep`` at once, since no run still to come can change it (as §24's decision,
docs/science.md §30): an object's four runs for a sum, the seed's two for (a)'s "no fewer on either seed" (§31,
amended in timing only); ``adopt`` needs all twelve runs; anything else is ``incomplete``. Each run's arm comes
from the config saved with it: its ``planner.initial_mean`` (absent in stores older than the option: ``policy``),
and its objective weights must be the defaults (§24's balanced runs are neither arm). Beside the counts, each
run's row carries what §31 reports with the verdict, not in it: its executed commands
(``benchmarks.action_stats``) and its grasps (``benchmarks.grasp_funnel``).

As with §24, the runs take more than one session, so each finished run's row is kept in the committed file given
to ``--runs`` (the row of the same target, arm and seed replaced), and the decision is taken over its rows.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import sqlalchemy as sa

from benchmarks.action_stats import action_rows
from benchmarks.grasp_funnel import funnel_rows
from benchmarks.weighting_decision import Decision, conclude, decision_main, tally
from benchmarks.weighting_decision import arm_of as weights_arm

ARMS = {"policy": "current", "previous": "previous"}  # planner.initial_mean -> arm
TARGETS = ("fridge", "knife", "cabinet")
SEEDS = (10, 11)
EXPLORED = 125
FRIDGE_MARGIN = 2
COUNTS = ("explored", "successes", "touched", "pinched", "moved")
FIGURES = ("translation_mean", "saturated", "lag1")
RUN_COLUMNS = ("target", "arm", "seed", "method", "status", *COUNTS, *FIGURES, "run", "name")
COLUMNS = ("row", "target", "arm", "seeds", *COUNTS, "criterion", "current", "previous", "met")


def arm_of(config: dict[str, Any]) -> str | None:
    """The arm of a run's saved config, or None when its objective weights are not the defaults."""
    planner = (config or {}).get("planner", {})
    if weights_arm(planner.get("weights", {})) != "current":
        return None
    return ARMS.get(planner.get("initial_mean", "policy"))


def store_rows(engine: sa.Engine) -> list[dict[str, Any]]:
    """One row per run of the store: its arm, status, oracle successes and grasp stages over its explored
    trajectories, and its executed commands' figures."""
    return development_rows(engine, arm_of)


def development_rows(engine: sa.Engine, arm: Callable[[dict[str, Any]], str | None],
                     extra: Callable[[sa.Engine], dict[int, dict[str, str]]] | None = None) -> list[dict[str, Any]]:
    """The rows of ``store_rows`` with each run's arm read from its saved config by ``arm`` (a run of neither
    arm is refused), and ``extra``'s columns per run id beside them (a development decision's own figures)."""
    from storage.models import Run

    with engine.connect() as connection:
        runs = {run.id: run for run in connection.execute(sa.select(Run.id, Run.config, Run.status, Run.method))}
    commands = {row["run"]: row for row in action_rows(engine, finished_only=False)}
    more = extra(engine) if extra is not None else {}
    rows = []
    for row in funnel_rows(engine, finished_only=False):
        run = runs[row["run"]]
        name = arm(run.config)
        if name is None:
            raise ValueError(f"run {row['run']} ({row['name']}) is neither arm: its config {run.config}")
        figures = commands[row["run"]]
        rows.append({**{key: row[key] for key in ("target", "seed", *COUNTS, "run", "name")}, "arm": name,
                     "method": run.method, "status": run.status.value,
                     **{key: f"{figures[key]:.3f}" for key in FIGURES}, **more.get(cast(int, row["run"]), {})})
    return rows


def decide(rows: list[dict[str, Any]]) -> Decision:
    """§31's rule over per-run rows (``store_rows``)."""
    missing, totals = tally(rows, TARGETS, ("current", "previous"), COUNTS, SEEDS, EXPLORED)
    per_seed = {(row["target"], row["arm"], int(row["seed"])): int(row["successes"]) for row in rows}

    def successes(target: str, arm: str) -> int:
        return totals[(target, arm)]["successes"]

    # Each criterion with whether the runs it reads have all finished: its object's four for a sum, the seed's
    # two for a per-seed comparison.
    def seed_final(seed: int) -> bool:
        return all(run_finished(rows, "fridge", arm, seed) for arm in ("current", "previous"))

    judged = [
        ((f"a: at least {FRIDGE_MARGIN} more successes", "fridge", successes("fridge", "current"),
          successes("fridge", "previous"), successes("fridge", "previous") - successes("fridge", "current")
          >= FRIDGE_MARGIN), not missing["fridge"]),
        *[((f"a: no fewer successes on seed {seed}", "fridge", per_seed.get(("fridge", "current", seed), 0),
            per_seed.get(("fridge", "previous", seed), 0),
            per_seed.get(("fridge", "previous", seed), 0) >= per_seed.get(("fridge", "current", seed), 0)),
           seed_final(seed)) for seed in SEEDS],
        *[((f"{letter}: successes not fewer", target, successes(target, "current"), successes(target, "previous"),
            successes(target, "previous") >= successes(target, "current")), not missing[target])
          for letter, target in (("b", "knife"), ("c", "cabinet"))],
    ]
    criteria = [criterion for criterion, _ in judged]
    final = [done for _, done in judged]
    return conclude(criteria, missing, totals, "previous", final)


def run_finished(rows: list[dict[str, Any]], target: str, arm: str, seed: int) -> bool:
    """True when the rows hold (target, arm, seed)'s run, alan's, finished with all its explored trajectories."""
    return any(row["target"] == target and row["arm"] == arm and int(row["seed"]) == seed and row["method"] == "alan"
               and row["status"] == "finished" and int(row["explored"]) == EXPLORED for row in rows)


def main(argv: list[str] | None = None) -> int:
    return decision_main(argv, __doc__.split("\n\n")[0], store_rows, decide, COLUMNS, "previous", RUN_COLUMNS,
                         ("seed", *COUNTS))


if __name__ == "__main__":
    raise SystemExit(main())
