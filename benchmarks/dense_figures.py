"""Dense figures of finished exploration runs, read from a lab's store: how far each run moved its target,
how often it touched and held it, how much change f_c saw, and how far its acting model lagged the
training schedule. The binary oracle success says whether a run crossed the threshold; these say how
close it came and how it behaved, per run (docs/science.md cites the CSV this writes).

    python -m benchmarks.dense_figures --db data/grid/alan.db --out docs/results/exploration_dense.csv
    python -m benchmarks.dense_figures --out docs/results/exploration_dense.csv \
        --cells docs/results/exploration_dense_cells.csv    # per object and method: mean and interval over seeds

``acting_updates`` is the weights version the last explored trajectory acted with times
``publish_every`` (the updates the acting model had seen); ``allowance`` is what the schedule owed then
(``pretrain_updates + updates_per_trajectory * explored-so-far``). A ratio below 1 means the trainer
lagged the sampler (the asynchronous schedule on a loaded machine).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

import numpy as np
import sqlalchemy as sa

COLUMNS = ("kitchen", "target", "method", "seed", "preset", "explored", "successes", "target_motion_mean",
           "target_motion_median", "target_motion_p90", "target_motion_max", "contact_steps_mean",
           "grasp_hold_mean", "grasp_hold_max", "change_sum_mean", "acting_updates", "allowance", "run", "name")


def dense_rows(engine: sa.Engine, finished_only: bool = True, explored: int | None = None) -> list[dict[str, object]]:
    """One row per run; ``explored`` keeps each run's first that many explored trajectories (runs of different
    lengths compared on the same budget)."""
    from storage.models import Run, Trajectory

    rows = []
    with engine.connect() as connection:
        # Only the columns read here: a store at an older revision (opened read-only, so never migrated) has them.
        runs = connection.execute(sa.select(Run.id, Run.name, Run.kitchen, Run.target, Run.method, Run.seed, Run.preset,
                                            Run.status, Run.config).order_by(Run.id)).all()
        for run in runs:
            if finished_only and run.status.value != "finished":
                continue
            trajectories = connection.execute(
                sa.select(Trajectory.index, Trajectory.success, Trajectory.change_total, Trajectory.info)
                .where(Trajectory.run_id == run.id, Trajectory.phase == "explore").order_by(Trajectory.index)).all()
            if explored is not None:
                trajectories = trajectories[:explored]
            if not trajectories:
                continue
            info = [row.info or {} for row in trajectories]

            def values(name: str, info: list[dict] = info) -> np.ndarray:
                return np.array([item.get(name, np.nan) for item in info], dtype=float)

            def reduce(function, array: np.ndarray, *args) -> float:
                """``function`` over the figures recorded; NaN, without numpy's warning, when none was (a store
                older than the instrumentation)."""
                return float(function(array, *args)) if np.isfinite(array).any() else float("nan")

            motion, hold = values("target_motion"), values("grasp_hold")
            schedule = run.config["schedule"]
            count = len(trajectories)
            last_version = info[-1].get("weights_version")
            rows.append({
                "kitchen": run.kitchen, "target": run.target, "method": run.method, "seed": run.seed,
                "preset": run.preset, "explored": count,
                "successes": int(sum(bool(row.success) for row in trajectories)),
                "target_motion_mean": reduce(np.nanmean, motion), "target_motion_median": reduce(np.nanmedian, motion),
                "target_motion_p90": reduce(np.nanpercentile, motion, 90), "target_motion_max": reduce(np.nanmax, motion),
                "contact_steps_mean": reduce(np.nanmean, values("contact_steps")),
                "grasp_hold_mean": reduce(np.nanmean, hold), "grasp_hold_max": reduce(np.nanmax, hold),
                "change_sum_mean": float(np.mean([row.change_total for row in trajectories])),
                "acting_updates": "" if last_version is None else int(last_version) * int(schedule["publish_every"]),
                "allowance": int(schedule["pretrain_updates"]) + int(schedule["updates_per_trajectory"]) * (count - 1),
                "run": run.id, "name": run.name or "",
            })
    return rows


def write_csv(rows: list[dict[str, object]], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow([f"{row[name]:.4f}" if isinstance(row[name], float) else row[name] for name in COLUMNS])


def arm_summary(path: Path, columns: tuple[str, ...] = ("target_motion_mean", "target_motion_p90", "successes")
                ) -> dict[str, dict[str, Any]]:
    """Rows of a CSV this module wrote, grouped by arm (the run name with its ``dev-<seed>-`` prefix dropped):
    each column's mean over the arm's seeds with its bootstrap 90 % interval over seeds (``core.reproduce.stats``)."""
    from core.reproduce.stats import bootstrap_interval

    with open(path) as handle:
        rows = list(csv.DictReader(handle))
    arms: dict[str, list[dict[str, str]]] = {}
    for row in rows:
        arms.setdefault(row["name"].split("-", 2)[-1], []).append(row)
    return {arm: {"seeds": sorted(int(row["seed"]) for row in items),
                  **{column: bootstrap_interval([float(row[column]) for row in items]) for column in columns}}
            for arm, items in arms.items()}


CELL_FIGURES = ("successes", "target_motion_mean", "target_motion_p90", "target_motion_max", "contact_steps_mean",
                "grasp_hold_mean", "change_sum_mean")
CELL_COLUMNS = ("preset", "target", "method", "seeds", "figure", "mean", "low", "high")


def cell_rows(path: Path, figures: tuple[str, ...] = CELL_FIGURES) -> list[dict[str, Any]]:
    """Rows of a CSV this module wrote, grouped by (preset, object, method) as ``alan results`` groups the
    successes: per dense figure, its mean over the cell's seeds with its bootstrap 90 % interval over seeds
    (``CELL_COLUMNS``; the binary successes first, the dense figures beside them)."""
    from core.goals.results import METHOD_ORDER, TARGET_ORDER
    from core.reproduce.report import _rank
    from core.reproduce.stats import bootstrap_interval

    with open(path) as handle:
        rows = list(csv.DictReader(handle))
    cells: dict[tuple[str, str, str], list[dict[str, str]]] = {}
    for row in rows:
        cells.setdefault((row["preset"], row["target"], row["method"]), []).append(row)
    out = []
    for key in sorted(cells, key=lambda key: (key[0], _rank(key[1], TARGET_ORDER), _rank(key[2], METHOD_ORDER))):
        items = sorted(cells[key], key=lambda row: int(row["seed"]))
        for figure in figures:
            interval = bootstrap_interval([float(row[figure]) for row in items])
            out.append({"preset": key[0], "target": key[1], "method": key[2],
                        "seeds": " ".join(row["seed"] for row in items), "figure": figure,
                        "mean": interval.mean, "low": interval.low, "high": interval.high})
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--db", type=Path, default=None, help="the lab's alan.db (opened read-only)")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    parser.add_argument("--all", action="store_true", help="also runs that are not finished")
    parser.add_argument("--explored", type=int, default=None, metavar="N",
                        help="each run's first N explored trajectories only (compare runs of different lengths)")
    parser.add_argument("--arms", action="store_true",
                        help="read --out's CSV back and print each arm's means over seeds with their intervals")
    parser.add_argument("--cells", type=Path, default=None, metavar="CSV",
                        help="read --out's CSV back and write here, per (preset, object, method), each dense figure's "
                             "mean over seeds with its bootstrap 90 %% interval")
    args = parser.parse_args(argv)
    if args.cells is not None:
        if args.out is None or not args.out.is_file():
            raise SystemExit("--cells reads the CSV named by --out, which must exist")
        from benchmarks.what_moved import write_table

        with open(args.cells, "w", newline="") as handle:
            write_table(cell_rows(args.out), handle, CELL_COLUMNS, 3)
        return 0
    if args.arms:
        if args.out is None or not args.out.is_file():
            raise SystemExit("--arms reads the CSV named by --out, which must exist")
        for arm, summary in arm_summary(args.out).items():
            figures = "; ".join(f"{name} {value.format(3)}" for name, value in summary.items() if name != "seeds")
            print(f"{arm} (seeds {', '.join(map(str, summary['seeds']))}): {figures}")
        return 0
    if args.db is None:
        parser.error("--db is needed, unless --arms or --cells reads --out back")
    if not args.db.is_file():
        raise SystemExit(f"no database at {args.db}")
    engine = sa.create_engine(f"sqlite:///file:{args.db}?mode=ro&uri=true")
    try:
        rows = dense_rows(engine, finished_only=not args.all, explored=args.explored)
    finally:
        engine.dispose()
    if args.out:
        write_csv(rows, args.out)
    else:
        import sys

        writer = csv.writer(sys.stdout)
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow([f"{row[name]:.3f}" if isinstance(row[name], float) else row[name] for name in COLUMNS])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
