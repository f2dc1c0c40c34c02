"""What each goal trial started from and what it did, read from lab stores (a goal cell of
``benchmarks/waves/goal_cell.sh``, or any store with goal trials): one row per trial with the trajectory kNN
retrieved for it (its stored index, whether the oracle judged it a success, how far the target moved in it, the step
matched to the goal and the distance there), how far the target moved in the trial and the oracle's verdict. It
separates a retrieval that found nothing near the goal from a refinement that lost what the retrieval found
(docs/science.md §34–35).

    python -m benchmarks.goal_trials data/goals14/*/ [--out FILE.csv]

Stores are opened read-only. ``moved`` and ``source_moved`` are the target's largest move from the trajectory's
first state (the lab's ``target_motion``, ``core.kitchen.layout.object_motions``: a door's angle or a panel's travel,
a free body's displacement in metres).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from benchmarks.goal_retrieval import target_motion
from benchmarks.what_moved import write_rows, write_table

COLUMNS = ("store", "target", "method", "seed", "features", "goal", "trial", "rank", "source_index", "source_success",
           "source_moved", "matched_step", "knn_distance", "moved", "success")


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
                         "rank": goal["rank"], "source_index": goal["source_index"],
                         "source_success": bool(source.success),
                         "source_moved": f"{target_motion(kitchen, target, source.object_state):.3f}",
                         "matched_step": goal["matched_step"], "knn_distance": f"{goal['knn_distance']:.4f}",
                         "moved": f"{target_motion(kitchen, target, trajectory.object_state):.3f}",
                         "success": goal["oracle_success"]})
        return rows
    finally:
        engine.dispose()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", help="store folders (each with alan.db)")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    args = parser.parse_args(argv)
    missing = [str(folder) for folder in args.folders if not (folder / "alan.db").is_file()]
    if missing:
        raise SystemExit(f"no store in: {', '.join(missing)}")
    write_rows([row for folder in args.folders for row in trial_rows(folder)], args.out,
               lambda rows, handle: write_table(rows, handle, COLUMNS, 3))
    return 0



if __name__ == "__main__":
    raise SystemExit(main())
