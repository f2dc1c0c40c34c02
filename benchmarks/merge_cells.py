"""Merge finished wave cells (``benchmarks/waves/cell.sh``) into the committed results: each cell's row, written by
``alan reproduce --results`` into the cell's ``exploration.csv``, into ``docs/results/exploration.csv``; the
dense figures of its store's finished runs (``benchmarks.dense_figures``) into ``docs/results/exploration_dense.csv``;
and what moved in them (``benchmarks.what_moved``), per run into ``docs/results/exploration_moved.csv`` and per
25 explored trajectories into ``docs/results/exploration_moved_blocks.csv``; and a cell's goal trials (its
``goals.csv``, written by ``alan reproduce --goal-results`` once its run has reached its object's goal:
``benchmarks/waves/goal_cell.sh``) into ``docs/results/goals.csv``. A session keeps only what is committed, so these
files, not the stores, are what later analyses read.

The files are keyed by (kitchen, target, method, seed, preset), the blocks also by their first trajectory: a
cell replaces its own rows and every other row is kept. A cell that has not finished (no row yet) is named and
skipped, so nothing unfinished is counted; likewise a goal row whose trials the cell's store does not hold.

A cell's ``wall_s`` is what ``alan reproduce`` measured, unless one of its sessions was killed (its log has a
``start`` line and no ``exit`` before the next ``start``): code before ``3df574b`` then counted nothing of that
session, code since counts it up to its last 30 s, so the figure is taken from the log and the store instead,
the same way for both: each clean session from its ``start`` to its ``exit`` line, each killed one from its
``start`` to the last trajectory it stored (a lower bound: the work of a trajectory cut short is not counted).

    python -m benchmarks.merge_cells data/grid9a/*/
    python -m benchmarks.merge_cells data/goals14/*/      # goal cells: their goals.csv only
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from datetime import datetime
from pathlib import Path

import sqlalchemy as sa

from benchmarks.dense_figures import COLUMNS as DENSE_COLUMNS
from benchmarks.dense_figures import dense_rows
from benchmarks.what_moved import COLUMNS as MOVED_COLUMNS
from benchmarks.what_moved import moved_rows, read_stores
from core.reproduce.report import ROW_KEY, GoalResult, merge_goal_results, merge_results, merge_rows
from core.reproduce.summary import read_goal_results, read_results

RESULTS = Path("docs/results/exploration.csv")
DENSE = Path("docs/results/exploration_dense.csv")
MOVED = Path("docs/results/exploration_moved.csv")
MOVED_BLOCKS = Path("docs/results/exploration_moved_blocks.csv")
GOALS = Path("docs/results/goals.csv")
BLOCK = 25


LOG_EVENT = re.compile(r"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ) (start|exit)\b")


def sessions(log: str) -> list[tuple[datetime, datetime | None, bool]]:
    """Each session of a cell's log: (its start, where it ended, whether it was killed). A clean session ends at
    its ``exit`` line; a killed one (no ``exit`` before the next ``start``, or none at all) at the next
    session's start, or None when none followed."""
    events = [(datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ"), kind) for stamp, kind in LOG_EVENT.findall(log)]
    found = []
    for position, (stamp, kind) in enumerate(events):
        if kind != "start":
            continue
        following = events[position + 1] if position + 1 < len(events) else None
        killed = following is None or following[1] == "start"
        found.append((stamp, following[0] if following else None, killed))
    return found


def logged_wall_s(cell: Path) -> float | None:
    """The cell's wall time from its log and store when a session of it was killed (``sessions``; a killed
    session counts up to the last trajectory it stored, and a session that started after the cell's last
    trajectory, a finished cell run again, not at all), else None (``alan reproduce``'s own figure stands)."""
    log = cell / "log"
    if not log.is_file():
        return None
    found = sessions(log.read_text(errors="replace"))
    if not any(killed for *_, killed in found):
        return None
    engine = sa.create_engine(f"sqlite:///file:{cell / 'alan.db'}?mode=ro&uri=true")
    try:
        with engine.connect() as connection:
            stored = [datetime.fromisoformat(str(value)) for (value,) in
                      connection.execute(sa.text("SELECT created_at FROM trajectories"))]
    finally:
        engine.dispose()
    last = max(stored, default=None)
    total = 0.0
    for start, end, killed in found:
        if last is not None and start > last:
            continue  # started after the last trajectory: a finished cell run again, which explores nothing
        if not killed:
            assert end is not None
            total += (end - start).total_seconds()
            continue
        inside = [stamp for stamp in stored if stamp >= start and (end is None or stamp < end)]
        if inside:
            total += (max(inside) - start).total_seconds()
    return total


def dense_strings(row: dict[str, object]) -> dict[str, str]:
    """A dense row as ``benchmarks.dense_figures.write_csv`` writes it (floats to four places)."""
    return {name: f"{row[name]:.4f}" if isinstance(row[name], float) else str(row[name]) for name in DENSE_COLUMNS}


def moved_strings(row: dict[str, object]) -> dict[str, str]:
    """A what-moved row as ``benchmarks.what_moved.write_csv`` writes it (floats to one place)."""
    return {name: f"{row[name]:.1f}" if isinstance(row[name], float) else str(row[name]) for name in MOVED_COLUMNS}


def merge_cells(cells: list[Path], results: Path = RESULTS, dense: Path = DENSE, moved: Path = MOVED,
                moved_blocks: Path = MOVED_BLOCKS) -> tuple[list[Path], list[Path]]:
    """Merge each finished cell; returns (merged, skipped). A cell is finished when its ``exploration.csv``
    exists; its store must then hold the finished run (SystemExit otherwise, before anything is written)."""
    finished = [cell for cell in cells if (cell / "exploration.csv").is_file()]
    skipped = [cell for cell in cells if cell not in finished]
    rows = []
    for cell in finished:
        logged = logged_wall_s(cell)
        rows += [result if logged is None else dataclasses.replace(result, wall_s=logged)
                 for result in read_results(cell / "exploration.csv")]
    stores = [cell / "alan.db" for cell in finished]
    figures = read_stores(stores, dense_rows)
    keys = {(row.kitchen, row.target, row.method, row.seed, row.preset) for row in rows}
    found = {(str(row["kitchen"]), str(row["target"]), str(row["method"]), int(str(row["seed"])), str(row["preset"]))
             for row in figures}
    if keys - found:
        raise SystemExit(f"no finished run in the stores for {sorted(keys - found)}")
    if rows:
        per_run = read_stores(stores, moved_rows)
        blocks = read_stores(stores, lambda engine: moved_rows(engine, block=BLOCK))
        merge_results(results, rows)
        merge_rows(dense, DENSE_COLUMNS, [dense_strings(row) for row in figures])
        merge_rows(moved, MOVED_COLUMNS, [moved_strings(row) for row in per_run])
        merge_rows(moved_blocks, MOVED_COLUMNS, [moved_strings(row) for row in blocks], key=(*ROW_KEY, "first"))
    return finished, skipped


def stored_trials(cell: Path) -> int:
    """Goal trials in the cell's store that have a verdict (the oracle's or an operator's)."""
    engine = sa.create_engine(f"sqlite:///file:{cell / 'alan.db'}?mode=ro&uri=true")
    try:
        with engine.connect() as connection:
            return int(connection.execute(sa.text(
                "SELECT count(*) FROM goal_trials WHERE oracle_success IS NOT NULL OR human_success IS NOT NULL"
            )).scalar_one())
    finally:
        engine.dispose()


def merge_goal_cells(cells: list[Path], goals: Path = GOALS) -> list[Path]:
    """Merge each cell's ``goals.csv`` into ``goals``; returns the cells merged. A row must be backed by the cell's
    store (at least its trials judged there; SystemExit otherwise, before anything is written)."""
    found = [cell for cell in cells if (cell / "goals.csv").is_file()]
    rows: list[GoalResult] = []
    for cell in found:
        cell_rows = read_goal_results(cell / "goals.csv")
        trials = stored_trials(cell)
        if sum(row.trials for row in cell_rows) > trials:
            raise SystemExit(f"{cell}: goals.csv counts {sum(row.trials for row in cell_rows)} trials, "
                             f"its store holds {trials} judged")
        rows += cell_rows
    if rows:
        merge_goal_results(goals, rows)
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cells", type=Path, nargs="+", help="cell folders (data/WAVE/TARGET-METHOD-SEED)")
    parser.add_argument("--results", type=Path, default=RESULTS, help=f"the results file (default {RESULTS})")
    parser.add_argument("--dense", type=Path, default=DENSE, help=f"the dense figures file (default {DENSE})")
    parser.add_argument("--moved", type=Path, default=MOVED, help=f"what moved, per run (default {MOVED})")
    parser.add_argument("--moved-blocks", type=Path, default=MOVED_BLOCKS,
                        help=f"what moved, per {BLOCK} explored trajectories (default {MOVED_BLOCKS})")
    parser.add_argument("--goals", type=Path, default=GOALS, help=f"the goal results file (default {GOALS})")
    args = parser.parse_args(argv)
    merged, skipped = merge_cells(args.cells, args.results, args.dense, args.moved, args.moved_blocks)
    reached = merge_goal_cells(args.cells, args.goals)
    for cell in merged:
        print(f"merged {cell}")
    for cell in reached:
        print(f"merged the goal trials of {cell}")
    for cell in skipped:
        if cell not in reached:
            print(f"not finished, skipped: {cell}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
