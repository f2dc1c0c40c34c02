"""What each explored trajectory moved, read from a lab's store: the target, only another object, or nothing,
with the change f_c saw in each group. An explorer that maximises the whole image's change can be drawn to
another object whose motion changes more cells than the target's (the pan beside the knife, docs/science.md
§22-23); the target's own figures (``benchmarks.dense_figures``) cannot show it.

    python -m benchmarks.what_moved --db data/grid*/alan.db --out docs/results/exploration_moved.csv
    python -m benchmarks.what_moved --db data/grid/alan.db --block 25   # the same, per 25 explored trajectories

Motions come from the stored object states (``core.kitchen.layout.object_motions``; an object moved past
``layout.MOVED_TOLERANCE``), so stores written before trajectories recorded ``others_moved`` are read the same way.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import sqlalchemy as sa

from core.kitchen import layout

COLUMNS = ("kitchen", "target", "method", "seed", "preset", "first", "explored", "successes", "target_moved",
           "other_only", "nothing", "change_target_moved_mean", "change_other_only_mean", "change_nothing_mean",
           "other_objects", "run", "name")
GROUPS = ("target_moved", "other_only", "nothing")


def classify(kitchen: str, target: str, object_states: np.ndarray) -> tuple[str, list[str]]:
    """One trajectory's group (``GROUPS``) and the other objects that moved in it."""
    motions = layout.object_motions(kitchen, object_states)
    others = sorted(label for label, motion in motions.items() if label != target and layout.moved(label, motion))
    if layout.moved(target, motions[target]):
        return "target_moved", others
    return ("other_only" if others else "nothing"), others


def moved_rows(engine: sa.Engine, finished_only: bool = True, block: int | None = None) -> list[dict[str, object]]:
    """One row per run (or per ``block`` of its explored trajectories, in order): the counts of each group, the
    mean Σc of each (NaN where a group is empty) and, for ``other_only``, which objects moved how often."""
    from storage.codecs import decode_array
    from storage.models import Trajectory, TrajectoryArrays

    rows: list[dict[str, object]] = []
    with engine.connect() as connection:
        for run in store_runs(connection, finished_only):
            for chunk in explored_blocks(connection, run, block, Trajectory.success, Trajectory.change_total,
                                         TrajectoryArrays.object_state):
                groups: dict[str, list[float]] = {name: [] for name in GROUPS}
                objects: Counter[str] = Counter()
                for row in chunk:
                    group, others = classify(run.kitchen, run.target, decode_array(row.object_state))
                    groups[group].append(float(row.change_total))
                    if group == "other_only":
                        objects.update(others)
                rows.append(block_row(run, chunk[0].position, len(chunk), {
                    "successes": int(sum(bool(row.success) for row in chunk)),
                    **{name: len(values) for name, values in groups.items()},
                    **{f"change_{name}_mean": float(np.mean(values)) if values else float("nan")
                       for name, values in groups.items()},
                    "other_objects": " ".join(f"{label}:{count}" for label, count in sorted(objects.items())),
                }))
    return rows


def store_runs(connection: sa.Connection, finished_only: bool, *columns) -> list:
    """The store's runs in id order (id, name, kitchen, target, method, seed, preset, status and ``columns``),
    only the finished ones with ``finished_only``."""
    from storage.models import Run

    runs = connection.execute(sa.select(Run.id, Run.name, Run.kitchen, Run.target, Run.method, Run.seed, Run.preset,
                                        Run.status, *columns).order_by(Run.id)).all()
    return [run for run in runs if not finished_only or run.status.value == "finished"]


def explored_blocks(connection: sa.Connection, run, block: int | None, *columns) -> list[Sequence]:
    """``run``'s explored trajectories in order (``position`` and ``columns``, from the trajectory and its arrays),
    in blocks of ``block`` (one block without)."""
    from storage.models import Trajectory, TrajectoryArrays

    trajectories = connection.execute(
        sa.select(Trajectory.index.label("position"), *columns)
        .join(TrajectoryArrays, TrajectoryArrays.trajectory_id == Trajectory.id)
        .where(Trajectory.run_id == run.id, Trajectory.phase == "explore").order_by(Trajectory.index)).all()
    size = block or max(len(trajectories), 1)
    return [trajectories[start:start + size] for start in range(0, len(trajectories), size)]


def block_row(run, first: int, explored: int, figures: Mapping[str, object]) -> dict[str, object]:
    """One CSV row of a per-run store figure: the run's identity, the block's first index and size, ``figures``."""
    return {"kitchen": run.kitchen, "target": run.target, "method": run.method, "seed": run.seed,
            "preset": run.preset, "first": int(first), "explored": explored, **figures, "run": run.id,
            "name": run.name or ""}


def write_table(rows: list[dict[str, object]], handle, columns: tuple[str, ...], digits: int,
                nan: str = "nan") -> None:
    """``rows`` as CSV under ``columns``, floats to ``digits`` places and NaN written as ``nan``."""
    writer = csv.writer(handle)
    writer.writerow(columns)
    for row in rows:
        writer.writerow([nan if isinstance(cell, float) and np.isnan(cell) else f"{cell:.{digits}f}"
                         if isinstance(cell, float) else cell for cell in (row[name] for name in columns)])


def read_stores(paths: list[Path], read) -> list:
    """``read(engine)``'s rows from each store in turn, opened read-only; SystemExit naming the missing ones, or
    the store whose reading raised ValueError."""
    missing = [str(path) for path in paths if not path.is_file()]
    if missing:
        raise SystemExit(f"no database at {', '.join(missing)}")
    rows: list = []
    for path in paths:
        engine = sa.create_engine(f"sqlite:///file:{path}?mode=ro&uri=true")
        try:
            rows += read(engine)
        except ValueError as error:
            raise SystemExit(f"{path}: {error}") from error
        finally:
            engine.dispose()
    return rows


def write_csv(rows: list[dict[str, object]], handle) -> None:
    write_table(rows, handle, COLUMNS, 1)


def store_arguments(parser: argparse.ArgumentParser, block_help: str) -> None:
    """The options every per-run store figure takes: --db, --out, --all, --block."""
    parser.add_argument("--db", type=Path, nargs="+", required=True, help="one or more lab stores (alan.db, opened read-only)")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    parser.add_argument("--all", action="store_true", help="also runs that are not finished")
    parser.add_argument("--block", type=int, default=None, metavar="N", help=block_help)


def checked_block(args: argparse.Namespace) -> int | None:
    if args.block is not None and args.block < 1:
        raise SystemExit("--block must be at least 1")
    return args.block


def write_rows(rows: list[dict[str, object]], out: Path | None, write: Callable[[list, Any], None]) -> None:
    """``write(rows, handle)`` into ``out`` (its folder made), or to standard output without one."""
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        with open(out, "w", newline="") as handle:
            write(rows, handle)
    else:
        write(rows, sys.stdout)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    store_arguments(parser, "one row per N explored trajectories instead of one per run (how a run's choice drifts)")
    args = parser.parse_args(argv)
    block = checked_block(args)
    write_rows(read_stores(args.db, lambda engine: moved_rows(engine, finished_only=not args.all, block=block)),
               args.out, write_csv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
