"""docs/science.md §24's decision, made by a command from the eight development stores: does ALAN's balanced
objective (its two terms standardised per plan, weighted equally) replace the current weights?

    python -m benchmarks.weighting_decision --db data/dev9/*/alan.db --out docs/results/dev_weighting_decision.csv

The rule was fixed before the runs (§24) and is written here as it stands there: ``balanced`` becomes the
default only if, summed over the development seeds 10 and 11, on both the cabinet and the knife (a) more
explored trajectories move the target than under ``current`` and (b) the oracle's successes are not fewer,
and on the knife (c) fewer trajectories move only another object. Each run is put in its arm by the planner
weights saved with it; a store whose weights are neither arm's is an error. The verdict is ``incomplete``
until every one of the eight runs has finished its 125 explored trajectories, whatever the partial sums say,
with one exception that the rule's form makes safe: it is a conjunction, so a criterion failed on an object
whose four runs have all finished cannot be undone by the other object's runs, and the verdict is then
``keep`` at once (docs/science.md §30); ``adopt`` always needs all eight. Counts come from
``benchmarks.what_moved`` (the stored object states); the CSV holds each arm's sums per target, each criterion
and the verdict.

A session keeps only what is committed, and the eight runs take more than one session (§27), so the per-run
counts are kept in a committed file too: with ``--runs docs/results/dev_weighting_runs.csv`` each finished run
of the stores given replaces the file's row of the same (target, arm, seed), the file is written back, and the
decision is taken over its rows (``--db`` may then be left out):

    python -m benchmarks.weighting_decision --db data/dev9/*/alan.db --runs docs/results/dev_weighting_runs.csv \
        --out docs/results/dev_weighting_decision.csv
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sqlalchemy as sa

from benchmarks.what_moved import moved_rows, read_stores

ARMS: dict[str, dict[str, Any]] = {
    "current": {"change": 1.0, "change_disagreement": 10.0, "latent_disagreement": 1.0, "normalize": False},
    "balanced": {"change": 1.0, "change_disagreement": 1.0, "latent_disagreement": 1.0, "normalize": True},
}
TARGETS = ("cabinet", "knife")
OTHER_ONLY_TARGETS = ("knife",)
SEEDS = (10, 11)
EXPLORED = 125
COUNTS = ("explored", "successes", "target_moved", "other_only", "nothing")
COLUMNS = ("row", "target", "arm", "seeds", *COUNTS, "criterion", "current", "balanced", "met")
RUN_COLUMNS = ("target", "arm", "seed", "method", "status", *COUNTS, "run", "name")


def arm_of(weights: dict[str, Any]) -> str | None:
    """The arm whose planner weights these are, or None."""
    for name, arm in ARMS.items():
        if set(weights) == set(arm) and all(float(weights[key]) == float(value) for key, value in arm.items()):
            return name
    return None


def store_rows(engine: sa.Engine) -> list[dict[str, Any]]:
    """One row per run of the store: ``what_moved``'s counts over its explored trajectories, its arm and status."""
    from storage.models import Run

    with engine.connect() as connection:
        runs = {run.id: run for run in connection.execute(sa.select(Run.id, Run.config, Run.status, Run.method))}
    rows = []
    for row in moved_rows(engine, finished_only=False):
        run = runs[row["run"]]
        weights = (run.config or {}).get("planner", {}).get("weights", {})
        arm = arm_of(weights)
        if arm is None:
            raise ValueError(f"run {row['run']} ({row['name']}) has planner weights {weights}, neither arm's")
        rows.append({**row, "arm": arm, "status": run.status.value, "method": run.method})
    return rows


def read_runs(path: Path, columns: tuple[str, ...] = RUN_COLUMNS,
              integers: tuple[str, ...] = ("seed", *COUNTS)) -> list[dict[str, Any]]:
    """The per-run rows of a file ``merge_runs`` wrote (none when it does not exist yet); ``integers`` are read
    as ints, the rest kept as strings."""
    if not path.is_file():
        return []
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != columns:
            raise SystemExit(f"{path}: columns {reader.fieldnames}, not {list(columns)}")
        return [{**row, **{name: int(row[name]) for name in integers}} for row in reader]


def merge_runs(path: Path, rows: list[dict[str, Any]], columns: tuple[str, ...] = RUN_COLUMNS,
               integers: tuple[str, ...] = ("seed", *COUNTS)) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The finished runs among ``rows`` replace the file's rows of the same (target, arm, seed); the file is
    written back (through a temporary file) and its rows returned, with the unfinished runs left out."""
    kept = {(row["target"], row["arm"], int(row["seed"])): row for row in read_runs(path, columns, integers)}
    unfinished = [row for row in rows if row["status"] != "finished"]
    for row in rows:
        if row["status"] == "finished":
            kept[(row["target"], row["arm"], int(row["seed"]))] = {name: row[name] for name in columns}
    merged = [kept[key] for key in sorted(kept)]
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    with open(partial, "w", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        writer.writeheader()
        writer.writerows(merged)
    partial.replace(path)
    return merged, unfinished


@dataclass(frozen=True)
class Decision:
    verdict: str  # "adopt", "keep" or "incomplete"
    reasons: list[str]
    totals: dict[tuple[str, str], dict[str, Any]]  # (target, arm) -> seeds and summed counts
    criteria: list[tuple[str, str, int, int, bool]]  # (criterion, target, current, balanced, met)


def tally(rows: list[dict[str, Any]], targets: tuple[str, ...], arms: tuple[str, ...], counts: tuple[str, ...],
          seeds: tuple[int, ...] = SEEDS, explored: int = EXPLORED
          ) -> tuple[dict[str, list[str]], dict[tuple[str, str], dict[str, Any]]]:
    """Per target, what is missing for a verdict (a seed not run, a run unfinished or not alan's), and per (target,
    arm) the seeds found and the ``counts`` summed over them."""
    missing: dict[str, list[str]] = {target: [] for target in targets}
    totals: dict[tuple[str, str], dict[str, Any]] = {}
    for target in targets:
        for arm in arms:
            runs = [row for row in rows if row["target"] == target and row["arm"] == arm]
            found = sorted(int(row["seed"]) for row in runs)
            if found != sorted(seeds):
                missing[target].append(f"{target}/{arm}: seeds {found}, not {list(seeds)}")
            for row in runs:
                if row["method"] != "alan":
                    missing[target].append(f"{target}/{arm}/seed {row['seed']}: method {row['method']}, not alan")
                if row["status"] != "finished" or int(row["explored"]) != explored:
                    missing[target].append(f"{target}/{arm}/seed {row['seed']}: {row['status']}, "
                                           f"{row['explored']} of {explored} explored")
            totals[(target, arm)] = {"seeds": " ".join(map(str, found)),
                                     **{name: sum(int(row[name]) for row in runs) for name in counts}}
    return missing, totals


def decide(rows: list[dict[str, Any]]) -> Decision:
    """§24's rule over per-run rows (``store_rows``)."""
    missing, totals = tally(rows, TARGETS, tuple(ARMS), COUNTS)
    criteria = []
    for target in TARGETS:
        current, balanced = totals[(target, "current")], totals[(target, "balanced")]
        criteria.append(("a: more trajectories move the target", target, current["target_moved"],
                         balanced["target_moved"], balanced["target_moved"] > current["target_moved"]))
        criteria.append(("b: successes not fewer", target, current["successes"], balanced["successes"],
                         balanced["successes"] >= current["successes"]))
    for target in OTHER_ONLY_TARGETS:
        current, balanced = totals[(target, "current")], totals[(target, "balanced")]
        criteria.append(("c: fewer move only another object", target, current["other_only"],
                         balanced["other_only"], balanced["other_only"] < current["other_only"]))
    return conclude(criteria, missing, totals, "balanced")


def conclude(criteria: list[tuple[str, str, int, int, bool]], missing: dict[str, list[str]],
             totals: dict[tuple[str, str], dict[str, Any]], arm: str, final: list[bool] | None = None) -> Decision:
    """The verdict of a conjunctive rule between ``current`` and ``arm``. A failed criterion whose runs have all
    finished decides it (no run still to come can change its counts); anything else waits for every run. A
    criterion's runs are its object's (``missing[target]`` empty) unless ``final`` says, per criterion, that the
    runs it reads have finished (a criterion on one seed reads that seed's runs only)."""
    final = final if final is not None else [not missing[target] for _, target, *_ in criteria]
    failed = [f"{criterion} on the {target}: current {c}, {arm} {b}"
              for (criterion, target, c, b, met), done in zip(criteria, final, strict=True) if not met and done]
    unfinished = [reason for reasons in missing.values() for reason in reasons]
    if failed:
        return Decision("keep", failed + [f"not needed for the verdict: {reason}" for reason in unfinished], totals,
                        criteria)
    if unfinished:
        return Decision("incomplete", unfinished, totals, criteria)
    return Decision("adopt", [], totals, criteria)


def write_decision(decision: Decision, handle, columns: tuple[str, ...], arm: str) -> None:
    """The decision as CSV: each arm's sums per target, each criterion (``current`` against ``arm``), the verdict."""
    writer = csv.DictWriter(handle, columns, restval="")
    writer.writeheader()
    for (target, name), total in decision.totals.items():
        writer.writerow({"row": "arm", "target": target, "arm": name, **total})
    for criterion, target, current, other, met in decision.criteria:
        writer.writerow({"row": "criterion", "target": target, "criterion": criterion, "current": current,
                         arm: other, "met": str(met).lower()})
    writer.writerow({"row": "verdict", "criterion": decision.verdict})


def decision_main(argv: list[str] | None, description: str, read: Callable[[sa.Engine], list[dict[str, Any]]],
                  decide_rows: Callable[[list[dict[str, Any]]], Decision], columns: tuple[str, ...], arm: str,
                  run_columns: tuple[str, ...], integers: tuple[str, ...]) -> int:
    """The command line of a development decision: stores (``--db``) read by ``read``, merged into the committed
    per-run file (``--runs``), decided by ``decide_rows`` and written (``--out``)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--db", type=Path, nargs="+", default=[], help="the development stores (opened read-only)")
    parser.add_argument("--runs", type=Path, default=None,
                        help="the committed per-run file: the stores' finished runs are merged into it and the "
                        "decision is taken over its rows")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    args = parser.parse_args(argv)
    if not args.db and args.runs is None:
        parser.error("give --db, --runs or both")
    rows = read_stores(args.db, read)
    if args.runs is not None:
        rows, unfinished = merge_runs(args.runs, rows, run_columns, integers)
        for row in unfinished:
            print(f"not finished, not merged: {row['target']}/{row['arm']}/seed {row['seed']} ({row['explored']} "
                  f"explored)", file=sys.stderr)
    decision = decide_rows(rows)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as handle:
            write_decision(decision, handle, columns, arm)
    else:
        write_decision(decision, sys.stdout, columns, arm)
    print(f"verdict: {decision.verdict}", *(f"  {reason}" for reason in decision.reasons), sep="\n", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    return decision_main(argv, __doc__.split("\n\n")[0], store_rows, decide, COLUMNS, "balanced", RUN_COLUMNS,
                         ("seed", *COUNTS))


if __name__ == "__main__":
    raise SystemExit(main())
