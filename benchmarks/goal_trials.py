"""What each goal trial started from and what it did, read from lab stores (a goal cell of
``benchmarks/waves/goal_cell.sh``, or any store with goal trials): one row per trial with the trajectory kNN
retrieved for it (its stored index, whether the oracle judged it a success, how far the target moved in it, the step
matched to the goal and the distance there), how far the target moved in the trial and the oracle's verdict. It
separates a retrieval that found nothing near the goal from a refinement that lost what the retrieval found
(docs/science.md §34–35).

    python -m benchmarks.goal_trials data/goals14/*/ [--out FILE.csv]
    python -m benchmarks.goal_trials data/goals16/CELL --merge docs/results/goal_trials.csv   # its rows replaced
    python -m benchmarks.goal_trials --summary docs/results/goal_trials.csv   # per cell: which phase it replayed

``source_phase`` is the phase the retrieved trajectory was collected in. A seed's ``random`` phase (its first
``random_trajectories``) is the same for every method (``core.explore.loop.trajectory_actor`` seeds it by seed and
index, and the first reset is seeded), so a success replaying it measures the shared warm-up, not the method
(docs/science.md §38); ``--summary`` counts those apart.

Stores are opened read-only. ``moved`` and ``source_moved`` are the target's largest move from the trajectory's
first state (the lab's ``target_motion``, ``core.kitchen.layout.object_motions``: a door's angle or a panel's travel,
a free body's displacement in metres).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

from benchmarks.goal_retrieval import target_motion
from benchmarks.what_moved import write_rows, write_table

COLUMNS = ("store", "target", "method", "seed", "features", "goal", "trial", "rank", "source_index", "source_phase",
           "source_success", "source_moved", "matched_step", "knn_distance", "moved", "success")
SUMMARY_COLUMNS = ("store", "target", "method", "seed", "features", "trials", "successes", "random_sources",
                   "random_successes")
"""``--summary``: per (store, feature space), its trials and successes, and how many of each replayed a
trajectory of the random phase."""


def trial_rows(folder: Path) -> list[dict[str, Any]]:
    """One row per goal trial of the store in ``folder`` (whose trajectory is stored), in the order recorded."""
    import sqlalchemy as sa

    from storage.db import make_engine
    from storage.store import TrajectoryStore

    engine = make_engine(f"sqlite:///file:{folder / 'alan.db'}?mode=ro&uri=true", autocheckpoint=False)
    try:
        with engine.connect() as connection:
            # A trial's trajectory is stored under a run of its own; goal_trials names the exploration run it used.
            trials = connection.execute(sa.text(
                "SELECT g.trajectory_id, g.run_id, r.kitchen, r.target, r.method, r.seed FROM goal_trials g "
                "JOIN runs r ON r.id = g.run_id WHERE g.trajectory_id IS NOT NULL ORDER BY g.id")).all()
        store = TrajectoryStore(engine)
        rows = []
        for trajectory_id, run_id, kitchen, target, method, seed in trials:
            trajectory = store.get(trajectory_id)
            goal = trajectory.info["goal"]
            source = store.load(run_id, goal["source_index"])
            rows.append({"store": str(folder), "target": target, "method": method, "seed": seed,
                         "features": goal["features"], "goal": goal["goal_id"], "trial": goal["trial"],
                         "rank": goal["rank"], "source_index": goal["source_index"], "source_phase": source.phase,
                         "source_success": bool(source.success),
                         "source_moved": f"{target_motion(kitchen, target, source.object_state):.3f}",
                         "matched_step": goal["matched_step"], "knn_distance": f"{goal['knn_distance']:.4f}",
                         "moved": f"{target_motion(kitchen, target, trajectory.object_state):.3f}",
                         "success": goal["oracle_success"]})
        return rows
    finally:
        engine.dispose()


def summary_rows(trials: list[dict[str, str]]) -> list[dict[str, Any]]:
    """``SUMMARY_COLUMNS`` rows of trial rows (as read back from a ``COLUMNS`` CSV), one per (store, feature
    space) in the order first seen."""
    cells: dict[tuple[str, str], dict[str, Any]] = {}
    for trial in trials:
        if trial["source_phase"] not in ("random", "explore"):
            raise ValueError(f"{trial['store']}: source_phase {trial['source_phase']!r} is neither random nor explore")
        cell = cells.setdefault((trial["store"], trial["features"]), {
            "store": trial["store"], "target": trial["target"], "method": trial["method"], "seed": trial["seed"],
            "features": trial["features"], "trials": 0, "successes": 0, "random_sources": 0, "random_successes": 0})
        success, random = trial["success"] == "True", trial["source_phase"] == "random"
        cell["trials"] += 1
        cell["successes"] += success
        cell["random_sources"] += random
        cell["random_successes"] += success and random
    return list(cells.values())


def read_trials(path: Path) -> list[dict[str, str]]:
    """The rows of a ``COLUMNS`` CSV; SystemExit where it is missing or has other columns."""
    if not path.is_file():
        raise SystemExit(f"no trials file: {path}")
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise SystemExit(f"{path}: columns {reader.fieldnames} are not goal_trials' {list(COLUMNS)}")
        return list(reader)


def merge_trials(path: Path, rows: list[dict[str, Any]], stores: list[str]) -> None:
    """``rows`` (of ``stores``) into the ``COLUMNS`` CSV at ``path``: the old rows of those stores go, the others
    stay in their order and the new follow; written through a temporary file."""
    kept = [row for row in read_trials(path) if row["store"] not in stores] if path.exists() else []
    partial = path.with_name(path.name + ".partial")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(partial, "w", newline="") as handle:
        write_table([*kept, *rows], handle, COLUMNS, 3)
    partial.replace(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", type=Path, nargs="*", help="store folders (each with alan.db)")
    parser.add_argument("--summary", type=Path, default=None, metavar="TRIALS_CSV",
                        help="summarise a CSV this command wrote, per store: trials, successes and how many of "
                             "each replayed a random-phase trajectory")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    parser.add_argument("--merge", type=Path, default=None, metavar="TRIALS_CSV",
                        help="merge the stores' rows into this CSV: the rows of each store given replace its old "
                             "ones, every other row is kept (the file is replaced whole, never half-written)")
    args = parser.parse_args(argv)
    if args.merge is not None and (args.out is not None or args.summary is not None):
        parser.error("--merge writes its own file: give it without --out or --summary")
    if args.summary is not None:
        if args.folders:
            parser.error("give store folders or --summary, not both")
        try:
            rows = summary_rows(read_trials(args.summary))
        except ValueError as error:
            raise SystemExit(str(error)) from None
        write_rows(rows, args.out, lambda rows, handle: write_table(rows, handle, SUMMARY_COLUMNS, 3))
        return 0
    if not args.folders:
        parser.error("give store folders, or --summary TRIALS_CSV")
    missing = [str(folder) for folder in args.folders if not (folder / "alan.db").is_file()]
    if missing:
        raise SystemExit(f"no store in: {', '.join(missing)}")
    rows = [row for folder in args.folders for row in trial_rows(folder)]
    if args.merge is not None:
        merge_trials(args.merge, rows, [str(folder) for folder in args.folders])
        return 0
    write_rows(rows, args.out, lambda rows, handle: write_table(rows, handle, COLUMNS, 3))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
