"""Which of ALAN's two terms ranks its planner's candidates, per block of explored trajectories: the median over
each block's trajectories of the change term's spread across CEM's candidates against the weighted change
disagreement's (``plan/spread_change`` / (w · ``plan/spread_change_disagreement``), each a trajectory's mean
over its plans; w the run's own ``planner.weights.change_disagreement``). Above 1 the change term decides the
ranking (docs/science.md §23, §28).

The spreads are logged before any standardisation. A run with ``planner.weights.normalize`` (``normalized`` true)
standardises both terms across each plan's candidates, so what ranks them there is 1 : w whatever the raw
spreads; its ratio says only how far apart the raw terms' scales were, not which term decided.

    python -m benchmarks.term_spreads --db data/grid9a/knife-alan-2/alan.db [--block 25]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import sqlalchemy as sa

from benchmarks.what_moved import read_stores

COLUMNS = ("kitchen", "target", "method", "seed", "preset", "first", "trajectories", "median_ratio", "normalized", "run",
           "name")


def spread_rows(engine: sa.Engine, block: int = 25) -> list[dict[str, object]]:
    """One row per run and block of ``block`` explored trajectories (runs that log no term spreads are left out)."""
    from storage.models import Metric, Run, Trajectory

    rows: list[dict[str, object]] = []
    with engine.connect() as connection:
        for run in connection.execute(sa.select(Run.id, Run.name, Run.kitchen, Run.target, Run.method, Run.seed,
                                                Run.preset, Run.config).order_by(Run.id)).all():
            weights = run.config["planner"]["weights"]
            weight, normalized = float(weights["change_disagreement"]), bool(weights.get("normalize", False))
            explored = [index for (index,) in connection.execute(
                sa.select(Trajectory.index).where(Trajectory.run_id == run.id, Trajectory.phase == "explore")
                .order_by(Trajectory.index))]
            values: dict[str, dict[int, float]] = {"plan/spread_change": {}, "plan/spread_change_disagreement": {}}
            for name, step, value in connection.execute(
                    sa.select(Metric.name, Metric.step, Metric.value)
                    .where(Metric.run_id == run.id, Metric.name.in_(list(values)))):
                values[name][int(step) - 1] = float(value)  # logged at the stored count: its index + 1
            change, disagreement = values.values()
            ratios = {index: change[index] / (weight * disagreement[index]) for index in explored
                      if index in change and disagreement.get(index, 0.0) > 0.0}
            if not ratios:
                continue
            for start in range(0, len(explored), block):
                chunk = [ratios[index] for index in explored[start:start + block] if index in ratios]
                if chunk:
                    rows.append({"kitchen": run.kitchen, "target": run.target, "method": run.method, "seed": run.seed,
                                 "preset": run.preset, "first": explored[start], "trajectories": len(chunk),
                                 "median_ratio": float(np.median(chunk)), "normalized": str(normalized).lower(),
                                 "run": run.id, "name": run.name or ""})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--db", type=Path, nargs="+", required=True, help="lab stores (alan.db, opened read-only)")
    parser.add_argument("--block", type=int, default=25, help="explored trajectories per row (default 25)")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    args = parser.parse_args(argv)
    if args.block < 1:
        raise SystemExit("--block must be at least 1")
    rows = read_stores(args.db, lambda engine: spread_rows(engine, args.block))
    handle = open(args.out, "w", newline="") if args.out else sys.stdout
    try:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow([f"{row[name]:.2f}" if isinstance(row[name], float) else row[name] for name in COLUMNS])
    finally:
        if args.out:
            handle.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
