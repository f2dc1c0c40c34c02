"""Whether two stores' runs share their random phase, trajectory by trajectory: the check that the runs of one seed
pair as the grid's paired comparisons assume (docs/science.md §40-41). The random phase that opens every run is
drawn from the seed alone, so two runs of one object and seed on one machine and one code, of any methods, store the
same first trajectories (§32); where they do not, they are different samples, and a comparison of what the two
explored afterwards is between two warm-ups as well as two methods.

    python -m benchmarks.warmup_check data/grid14/cabinet-alan-3/alan.db data/grid14/cabinet-lexa-3/alan.db
    python -m benchmarks.warmup_check A.db B.db --out docs/results/warmup_check.csv   # one row per trajectory

Each store must hold one run (a cell's store does), or name it with ``--run-a``/``--run-b``; runs of different
kitchens, targets, seeds or presets are refused. Compared, for each random-phase index both runs stored: the
actions, proprioception, object states, change images and change sums (exactly, and each float array's largest
difference), and the oracle's verdict. Exit status 0 when every compared trajectory is identical, 1 otherwise.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sqlalchemy as sa

from benchmarks.what_moved import read_stores, store_runs

ARRAYS = ("actions", "proprio", "object_state", "change", "change_sum")
COLUMNS = ("index", "identical", "success_a", "success_b", *(f"{name}_max_diff" for name in ARRAYS))
IDENTITY = ("kitchen", "target", "seed", "preset")


def store_run(connection: sa.Connection, run_id: int | None):
    """The store's run ``run_id``, or its only run; ValueError otherwise."""
    runs = store_runs(connection, finished_only=False)
    if run_id is not None:
        chosen = [run for run in runs if run.id == run_id]
        if not chosen:
            raise ValueError(f"no run {run_id} (runs: {', '.join(str(run.id) for run in runs) or 'none'})")
        return chosen[0]
    if len(runs) != 1:
        raise ValueError(f"{len(runs)} runs in the store; name one (runs: {', '.join(str(run.id) for run in runs)})")
    return runs[0]


@dataclass(frozen=True)
class Stored:
    """One stored random-phase trajectory: the oracle's verdict and its decoded arrays (``ARRAYS``)."""

    success: bool
    arrays: dict[str, np.ndarray]


def random_phase(connection: sa.Connection, run_id: int) -> dict[int, Stored]:
    """The run's random-phase trajectories by index."""
    from storage.codecs import decode_array
    from storage.models import Trajectory, TrajectoryArrays

    rows = connection.execute(
        sa.select(Trajectory.index.label("position"), Trajectory.success,
                  *(getattr(TrajectoryArrays, name) for name in ARRAYS))
        .join(TrajectoryArrays, TrajectoryArrays.trajectory_id == Trajectory.id)
        .where(Trajectory.run_id == run_id, Trajectory.phase == "random").order_by(Trajectory.index)).all()
    return {int(row.position): Stored(bool(row.success), {name: decode_array(getattr(row, name)) for name in ARRAYS})
            for row in rows}


def largest_difference(a: np.ndarray, b: np.ndarray) -> float:
    """The largest absolute difference of two arrays (of booleans: the count of differing cells); inf when their
    shapes differ."""
    if a.shape != b.shape:
        return float("inf")
    if a.dtype == bool or b.dtype == bool:
        return float(np.count_nonzero(a != b))
    return float(np.max(np.abs(a.astype(np.float64) - b.astype(np.float64)), initial=0.0))


def load(engine: sa.Engine, run_id: int | None) -> tuple[Any, dict[int, Stored]]:
    """The store's run (``store_run``) and its random-phase trajectories."""
    with engine.connect() as connection:
        run = store_run(connection, run_id)
        return run, random_phase(connection, run.id)


def compare(a: tuple[Any, dict[int, Stored]], b: tuple[Any, dict[int, Stored]]
            ) -> tuple[list[dict[str, Any]], list[str]]:
    """One row per random-phase index both runs stored (``COLUMNS``), and the lines that say what was compared:
    each run, the indices only one of them holds. ``a`` and ``b`` are what ``load`` read. ValueError for runs that
    are not of one setting and seed."""
    (first, trajectories_a), (second, trajectories_b) = a, b
    different = [name for name in IDENTITY if getattr(first, name) != getattr(second, name)]
    if different:
        raise ValueError("the runs differ in " + ", ".join(
            f"{name} ({getattr(first, name)} against {getattr(second, name)})" for name in different))
    lines = [f"{label}: run {run.id}, {run.kitchen}/{run.target} {run.method} seed {run.seed} at {run.preset}, "
             f"{len(held)} random-phase trajectories"
             for label, run, held in (("a", first, trajectories_a), ("b", second, trajectories_b))]
    only = sorted(set(trajectories_a) ^ set(trajectories_b))
    if only:
        lines.append(f"held by one run only, not compared: {', '.join(map(str, only))}")
    rows: list[dict[str, Any]] = []
    for index in sorted(set(trajectories_a) & set(trajectories_b)):
        one, other = trajectories_a[index], trajectories_b[index]
        differences = {f"{name}_max_diff": largest_difference(one.arrays[name], other.arrays[name]) for name in ARRAYS}
        rows.append({"index": index, "success_a": int(one.success), "success_b": int(other.success),
                     "identical": int(one.success == other.success and all(
                         np.array_equal(one.arrays[name], other.arrays[name]) for name in ARRAYS)), **differences})
    return rows, lines


def verdict(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return "nothing compared: the runs share no random-phase index"
    differing = [row["index"] for row in rows if not row["identical"]]
    successes = (sum(int(row["success_a"]) for row in rows), sum(int(row["success_b"]) for row in rows))
    if not differing:
        return f"identical: {len(rows)} of {len(rows)} random-phase trajectories ({successes[0]} successes)"
    return (f"different: {len(differing)} of {len(rows)} random-phase trajectories differ, the first at index "
            f"{differing[0]} (successes {successes[0]} against {successes[1]})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path, help="a lab store (alan.db, opened read-only)")
    parser.add_argument("b", type=Path, help="the store to compare it with")
    parser.add_argument("--run-a", type=int, default=None, help="the run of A (default: its only run)")
    parser.add_argument("--run-b", type=int, default=None, help="the run of B (default: its only run)")
    parser.add_argument("--out", type=Path, default=None, help="also write one row per compared trajectory here")
    args = parser.parse_args(argv)
    (first,) = read_stores([args.a], lambda engine: [load(engine, args.run_a)])
    (second,) = read_stores([args.b], lambda engine: [load(engine, args.run_b)])
    try:
        rows, lines = compare(first, second)
    except ValueError as error:
        raise SystemExit(str(error)) from error
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as handle:
            writer = csv.DictWriter(handle, COLUMNS)
            writer.writeheader()
            writer.writerows({name: f"{value:g}" if isinstance(value, float) else value for name, value in row.items()}
                             for row in rows)
    print("\n".join([*lines, verdict(rows)]), file=sys.stdout)
    return 0 if rows and all(row["identical"] for row in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
