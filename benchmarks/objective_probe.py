"""What a finished run's networks do under other objective weightings: same model, same fresh starts.

Run: ``MUJOCO_GL=egl .venv/bin/python -m benchmarks.objective_probe --run-dir data/grid/runs/1 --starts 16 --out probe.csv``.

The run's last checkpoint (world model, change ensemble, AWR policy: what its planner acted with at the end)
plans from fresh kitchens (``reset(seed)`` for seeds ``--first-start`` and up: the kitchen as authored, the arm
at the visual prior) under each weighting of ALAN's two terms, environment change and change-space
disagreement. Every weighting sees the same networks, starts and planner budget, so the comparison isolates
the objective. Each trajectory is classified by what it moved (``benchmarks.what_moved``). It answers "which
object does this objective go for, given what the model has learnt?" (docs/science.md §23); it trains
nothing, so it cannot say what a run under another weighting would have learnt. A diagnostic: settings are
chosen on development-seed runs, not here.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from core.planning.objectives import ObjectiveWeights

WEIGHTINGS: dict[str, ObjectiveWeights] = {
    "current": ObjectiveWeights(),
    "disagreement_30": ObjectiveWeights(change_disagreement=30.0),
    "disagreement_100": ObjectiveWeights(change_disagreement=100.0),
    "balanced": ObjectiveWeights(change_disagreement=1.0, normalize=True),
    "disagreement_only": ObjectiveWeights(change=0.0, change_disagreement=1.0),
}
"""ALAN's weightings: the lab's default (change 1, change disagreement 10), heavier disagreement, the two terms
standardised per plan with equal weights (§11's balanced objective), and the disagreement alone."""


def probe(run_dir: Path, starts: int, first_start: int, weightings: list[str], data_dir: Path,
          progress: Any = lambda message: None) -> dict[str, Any]:
    """Every weighting from every start; one row per trajectory."""
    from benchmarks.what_moved import classify
    from core.change import change_images
    from core.change.checkpoints import load_segmenter
    from core.explore.actors import method_actor
    from core.explore.agent import ExplorationAgent
    from core.explore.checkpoint import load_checkpoint, load_config
    from core.explore.rollout import collect_trajectory
    from core.kitchen import AlanKitchenEnv
    from core.runtime import configure_threads, select_device

    config = load_config(run_dir)
    if config.method != "alan":
        raise ValueError(f"{run_dir} is a {config.method} run; the weightings are ALAN's")
    checkpoint = load_checkpoint(run_dir)
    if checkpoint is None:
        raise ValueError(f"{run_dir} has no checkpoint")
    configure_threads()
    device = select_device(config.device)
    trained = ExplorationAgent(config, device)
    trained.load_training_state(checkpoint["agent"])
    segmenter = load_segmenter(data_dir, device=device)

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, config.change, reference="first")

    env = AlanKitchenEnv(kitchen=config.kitchen, target=config.target, image_size=config.env.image_size,
                         episode_length=config.env.episode_length, reset_mode=config.env.reset_mode,
                         controller=config.env.controller)
    rows = []
    try:
        for name in weightings:
            variant = dataclasses.replace(config, planner=dataclasses.replace(config.planner, weights=WEIGHTINGS[name]))
            agent = ExplorationAgent(variant, device)
            agent.load_weights(trained.weights())
            for start in range(first_start, first_start + starts):
                sequence = np.random.SeedSequence([start, 7])
                seed = int(sequence.generate_state(1)[0])
                generator = torch.Generator(device=device).manual_seed(seed)
                # The AWR proposal's imagined rollout draws from torch's global generator: seeding it per start
                # makes each trajectory independent of the weightings and starts that ran before it.
                torch.manual_seed(seed)
                actor = method_actor(agent, generator, lambda: None)
                began = time.perf_counter()
                trajectory, _ = collect_trajectory(env, actor, labeller, "explore", seed=start)
                group, others = classify(config.kitchen, config.target, trajectory.object_state)
                rows.append({"weighting": name, "start": start, "group": group, "others": others,
                             "success": bool(trajectory.success), "change_sum": float(trajectory.change_sum.sum()),
                             "motion": float(trajectory.info["target_motion"]),
                             "seconds": time.perf_counter() - began, "metrics": actor.metrics()})
            progress(f"{name}: {summarise(rows)[name]}")
    finally:
        env.close()
    return {"run_dir": str(run_dir), "kitchen": config.kitchen, "target": config.target, "seed": config.seed,
            "updates": int(checkpoint["updates"]), "stored": int(checkpoint["stored"]), "rows": rows}


def summarise(rows: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per weighting: trajectories by what they moved, successes, mean target motion and Σc."""
    table: dict[str, dict[str, float]] = {}
    for name in dict.fromkeys(row["weighting"] for row in rows):
        mine = [row for row in rows if row["weighting"] == name]
        groups = [row["group"] for row in mine]
        table[name] = {"trajectories": len(mine), "target_moved": groups.count("target_moved"),
                       "other_only": groups.count("other_only"), "nothing": groups.count("nothing"),
                       "successes": sum(row["success"] for row in mine),
                       "motion": float(np.mean([row["motion"] for row in mine])),
                       "change_sum": float(np.mean([row["change_sum"] for row in mine]))}
    return table


CSV_COLUMNS = ("kitchen", "target", "seed", "run_dir", "first_start", "weighting", "trajectories", "target_moved",
               "other_only", "nothing", "successes", "motion", "change_sum")
"""``--out``'s columns: one row per (run, weighting), ``summarise``'s figures."""


def write_csv(results: list[dict[str, Any]], path: Path, first_start: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for result in results:
            for name, row in summarise(result["rows"]).items():
                values = {**row, "kitchen": result["kitchen"], "target": result["target"], "seed": result["seed"],
                          "run_dir": result["run_dir"], "first_start": first_start, "weighting": name}
                writer.writerow([f"{values[key]:.4f}" if isinstance(values[key], float) else values[key]
                                 for key in CSV_COLUMNS])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-dir", type=Path, nargs="+", required=True,
                        help="one or more finished ALAN runs' directories (runs/<id>)")
    parser.add_argument("--starts", type=int, default=16)
    parser.add_argument("--first-start", type=int, default=20_000, help="the first fresh kitchen's seed")
    parser.add_argument("--weightings", nargs="+", default=list(WEIGHTINGS), choices=list(WEIGHTINGS))
    parser.add_argument("--out", type=Path, default=None, help="write each run's summary per weighting to this CSV")
    parser.add_argument("--json", action="store_true", help="print every trajectory's row, a list with one entry a run")
    args = parser.parse_args(argv)
    if args.starts < 1:
        raise SystemExit("--starts must be at least 1")
    from core.explore.checkpoint import CONFIG_NAME
    from server.settings import Settings

    missing = [str(path) for path in args.run_dir if not (path / CONFIG_NAME).is_file()]
    if missing:
        raise SystemExit(f"no run at {', '.join(missing)} (a run's directory holds {CONFIG_NAME})")
    results = []
    for run_dir in args.run_dir:
        try:
            result = probe(run_dir, args.starts, args.first_start, args.weightings, Settings.from_env().data_dir,
                           progress=lambda message: print(message, file=sys.stderr, flush=True))
        except ValueError as error:
            raise SystemExit(str(error)) from None
        result["summary"] = summarise(result["rows"])
        results.append(result)
        if not args.json:
            for name, row in result["summary"].items():
                print(f"{result['kitchen']}/{result['target']} {name}: {row}")
    if args.out:
        write_csv(results, args.out, args.first_start)
    if args.json:
        json.dump(results, sys.stdout, indent=2)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
