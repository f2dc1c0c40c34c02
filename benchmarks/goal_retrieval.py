"""Does goal reaching's kNN retrieve what the run found? For a store whose run has reached a captured goal (a goal
cell of ``benchmarks/waves/goal_cell.sh``, or any lab store), rank the run's trajectories for the goal as
``core.goals.reach.retrieve_for_goal`` does (each trajectory's nearest frame to the goal in the feature space phi,
Eq. gc-policy), once per feature space asked for, and say where the trajectories the oracle judged successes rank,
and how far the object moved in the top two (the ones reaching executes).

    python -m benchmarks.goal_retrieval --data data/goals14/fridge-lexa-0 --features tcn pixels [--json]
    python -m benchmarks.goal_retrieval --data data/dev11/fridge-10-current data/dev9/knife-11-current --capture \
        --features tcn pixels world_model --out docs/results/goal_retrieval_dev.csv

With ``--capture`` the goal is captured now, in memory, as ``alan reproduce`` captures it (the scripted expert, the
first reset seed of 0-2 that reaches it, at the run's image size), and every run of the store is ranked for it: so a
store that never reached a goal (a development run) can be probed without writing to it.

The store is opened read-only and nothing is trained except what ``fit`` does for a feature space (``tcn`` loads
the kitchen's cache from the store's folder, or trains it there; ``pixels`` needs nothing). One row per (run, goal,
features): trajectories searched, successes among them, the best rank of a success (1 = retrieved first) and every
success's rank, the top two's stored index, oracle success, matched step and the target's largest displacement
(``core.kitchen.layout.object_motions``, the lab's own ``target_motion``: a door's angle or a panel's travel, a free
body's displacement in metres), and how far the target lay from rest at each success's start and at the top two's
(``success_offsets``, ``start`` in the top two: 0 for a trajectory that began with the kitchen as a seeded reset
leaves it; in continual play most do not, docs/science.md §38).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.what_moved import write_rows, write_table

COLUMNS = ("store", "run", "goal", "target", "method", "seed", "features", "searched", "successes", "best_success_rank",
           "success_ranks", "success_offsets", "top1", "top2")


def target_motion(kitchen: str, target: str, object_state: np.ndarray) -> float:
    """How far the target moved over a trajectory: the lab's ``target_motion`` (``core.kitchen.layout``)."""
    from core.kitchen.layout import object_motions

    return object_motions(kitchen, object_state)[target]


def start_offset(kitchen: str, target: str, rest: np.ndarray, trajectory: Any) -> float:
    """How far the target lay from ``rest`` (a seeded reset's object state) at the trajectory's first step."""
    return target_motion(kitchen, target, np.stack([rest, trajectory.object_state[0]]))


def describe(kitchen: str, target: str, entry: tuple[int, Any], step: int, rest: np.ndarray,
             kind: str | None = None) -> str:
    """A retrieved trajectory as the rows show it: its stored index, its ``kind`` where given (a probe's candidate
    kind), oracle verdict, matched step, how far the target moved in it and how far from rest it started."""
    index, trajectory = entry
    return (f"{index} ({'' if kind is None else kind + ', '}{'success' if trajectory.success else 'no success'}, "
            f"step {step}, moved "
            f"{target_motion(kitchen, target, trajectory.object_state):.3f}, start "
            f"{start_offset(kitchen, target, rest, trajectory):.3f})")


def captured_goal(kitchen: str, target: str, image_size: int) -> Any:
    """The goal ``alan reproduce`` would capture for ``target`` (the first of its reset seeds whose expert reaches
    it), as a GoalSpec, stored nowhere."""
    from core.goals import capture_goal
    from server.services.reproduce import GOAL_SEEDS

    failures = []
    for seed in GOAL_SEEDS:
        try:
            return capture_goal(kitchen, target, image_size=image_size, seed=seed).goal
        except RuntimeError as error:
            failures.append(str(error))
    raise SystemExit(f"no goal for {target}: {'; '.join(failures)}")


def retrieval_rows(data_dir: Path, features: list[str], device: str = "cpu", capture: bool = False
                   ) -> list[dict[str, Any]]:
    """One row per (run with goal trials, its goal, feature space) of the store in ``data_dir``; with ``capture``,
    per (run, feature space) for a goal captured now (goal column "captured")."""
    import sqlalchemy as sa

    from core.goals import load_run_context
    from core.goals.reach import ReachConfig, retrieve_for_goal
    from server.services.reach import goal_spec_from_row
    from storage import crud
    from storage.db import make_engine, session_factory
    from storage.store import TrajectoryStore

    engine = make_engine(f"sqlite:///file:{data_dir / 'alan.db'}?mode=ro&uri=true", autocheckpoint=False)
    rows: list[dict[str, Any]] = []
    try:
        with engine.connect() as connection:
            pairs = (connection.execute(sa.text("SELECT id, NULL FROM runs ORDER BY id")).all() if capture else
                     connection.execute(sa.text("SELECT DISTINCT run_id, goal_id FROM goal_trials ORDER BY run_id, "
                                                "goal_id")).all())
        store = TrajectoryStore(engine)
        sessions = session_factory(engine, read_only=True)
        for run_id, goal_id in pairs:
            run = load_run_context(run_id, store, data_dir=data_dir, device=device)
            size = run.trajectories[0][1].frames.shape[1]
            if capture:
                goal = captured_goal(run.kitchen, run.target, size)
            else:
                with sessions() as session:
                    goal_row = crud.get_goal(session, goal_id)
                    assert goal_row is not None, goal_id
                    goal = goal_spec_from_row(goal_row, size)
            successes = [bool(trajectory.success) for _, trajectory in run.trajectories]
            env = run.make_env()
            try:  # every seeded reset leaves the objects at rest (only the arm differs)
                rest = np.asarray(env.reset(seed=0)[1]["object_state"])
            finally:
                env.close()
            for name in features:
                ranked, _ = retrieve_for_goal(goal, run, ReachConfig(features=name, seed=run.seed))
                ranks = [rank + 1 for rank, match in enumerate(ranked) if successes[match.trajectory]]
                tops = [describe(run.kitchen, run.target, run.trajectories[match.trajectory], match.step, rest)
                        for match in ranked[:2]]
                offsets = [start_offset(run.kitchen, run.target, rest, run.trajectories[match.trajectory][1])
                           for match in ranked if successes[match.trajectory]]
                rows.append({"store": str(data_dir), "run": run_id, "goal": "captured" if capture else goal_id, "target": run.target, "method": run.method,
                             "seed": run.seed, "features": name, "searched": len(ranked), "successes": len(ranks),
                             "best_success_rank": ranks[0] if ranks else "",
                             "success_ranks": " ".join(map(str, ranks)),
                             "success_offsets": " ".join(f"{offset:.3f}" for offset in offsets), "top1": tops[0],
                             "top2": tops[1] if len(tops) > 1 else ""})
    finally:
        engine.dispose()
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, nargs="+", required=True,
                        help="store folders (each with alan.db, runs/, features/)")
    parser.add_argument("--features", nargs="+", default=["tcn"], help="feature spaces phi (default tcn)")
    parser.add_argument("--capture", action="store_true",
                        help="capture the run's goal now (in memory) and rank every run of the store for it")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    parser.add_argument("--json", action="store_true", help="print one JSON object per row instead of a CSV")
    args = parser.parse_args(argv)
    missing = [str(folder) for folder in args.data if not (folder / "alan.db").is_file()]
    if missing:
        raise SystemExit(f"no store in: {', '.join(missing)}")
    rows = [row for folder in args.data for row in retrieval_rows(folder, args.features, args.device, args.capture)]
    if args.json:
        for row in rows:
            print(json.dumps(row))
        return 0
    write_rows(rows, args.out, lambda rows, handle: write_table(rows, handle, COLUMNS, 3))
    return 0



if __name__ == "__main__":
    raise SystemExit(main())
