"""Does a run's world model know which action sequences change the scene? Offline, from the store.

ALAN plans on the change head's imagined change, so the model has to rank action sequences by the
change they will cause. This loads one run's final world model and, for stored trajectories of the
same setting (its own and other runs', which it never trained on), compares

- *filtered*: the change head on the posterior (the model has seen the frames) against the realised
  c_t, per step: how well r_theta reads change off a state;
- *imagined*: the change head along an open-loop prior rollout from x_0 under the executed actions
  (what the planner sees), summed over the trajectory, against the realised Σ_t |c_t|;

reported per source run as Pearson and Spearman correlations over trajectories, and the share of
realised change the imagination recovers. Each correlation is over that run's explored trajectories.

    python -m benchmarks.change_prediction --data data/grid --model-run 1 --runs 1 2 3 [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch


def _ranks(values: np.ndarray) -> np.ndarray:
    order = np.argsort(values, kind="stable")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(len(values))
    # average ties
    for value in np.unique(values):
        tied = values == value
        if tied.sum() > 1:
            ranks[tied] = ranks[tied].mean()
    return ranks


def correlations(predicted: np.ndarray, realised: np.ndarray) -> dict[str, float]:
    if len(predicted) < 3 or predicted.std() == 0 or realised.std() == 0:
        return {"pearson": float("nan"), "spearman": float("nan")}
    return {"pearson": float(np.corrcoef(predicted, realised)[0, 1]),
            "spearman": float(np.corrcoef(_ranks(predicted), _ranks(realised))[0, 1])}


@torch.no_grad()
def evaluate(world_model: Any, trajectories: list[Any], batch: int = 25) -> dict[str, Any]:
    """Filtered and imagined change of each trajectory (all of the same length) against its realised change."""
    imagined_sums, filtered_sums, realised_sums = [], [], []
    for start in range(0, len(trajectories), batch):
        chunk = trajectories[start:start + batch]
        frames = torch.from_numpy(np.stack([t.frames for t in chunk], 1))  # (T+1, B, H, W, 3)
        actions = torch.from_numpy(np.stack([t.actions for t in chunk], 1)).float()  # (T, B, A)
        realised = np.stack([t.change.reshape(len(t.change), -1).sum(-1) for t in chunk], 1)  # (T+1, B)
        posterior = world_model.observe(frames, actions)
        first = posterior[0]
        filtered = world_model.change(posterior, first).flatten(-2).sum(-1).numpy()  # (T+1, B)
        imagined = world_model.change(world_model.imagine(first, actions), first).flatten(-2).sum(-1).numpy()  # (T, B)
        imagined_sums.append(imagined.sum(0))
        filtered_sums.append(filtered[1:].sum(0))
        realised_sums.append(realised[1:].sum(0))
    imagined_sum, filtered_sum, realised_sum = (np.concatenate(values) for values in
                                                (imagined_sums, filtered_sums, realised_sums))
    return {
        "trajectories": len(trajectories),
        "realised_change_mean": float(realised_sum.mean()),
        "imagined_change_mean": float(imagined_sum.mean()),
        "filtered_change_mean": float(filtered_sum.mean()),
        "imagined": correlations(imagined_sum, realised_sum),
        "filtered": correlations(filtered_sum, realised_sum),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, required=True, help="the lab's data directory (alan.db, runs/)")
    parser.add_argument("--model-run", type=int, required=True, help="the run whose final world model is used")
    parser.add_argument("--runs", type=int, nargs="+", required=True, help="runs whose explored trajectories are scored")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    from core.explore.checkpoint import load_checkpoint, load_config
    from core.models import WorldModel
    from core.runtime import configure_threads
    from storage.db import make_engine
    from storage.store import TrajectoryStore

    configure_threads()
    directory = args.data / "runs" / str(args.model_run)
    config, checkpoint = load_config(directory), load_checkpoint(directory)
    if checkpoint is None:
        raise SystemExit(f"run {args.model_run} has no checkpoint in {directory}")
    world_model = WorldModel(config.world_model, "cpu")
    world_model.load_training_state(checkpoint["agent"]["world_model"])
    world_model.eval()
    engine = make_engine(f"sqlite:///{args.data / 'alan.db'}")
    store = TrajectoryStore(engine)
    report: dict[str, Any] = {"model_run": args.model_run, "model_method": config.method, "runs": {}}
    try:
        for run_id in args.runs:
            trajectories = [store.load(run_id, index) for index in range(store.count(run_id))]
            explored = [t for t in trajectories if t.phase == "explore"]
            report["runs"][str(run_id)] = {"method": explored[0].info.get("method") if explored else None,
                                           **evaluate(world_model, explored)}
    finally:
        engine.dispose()
    if args.json:
        print(json.dumps(report))
    else:
        print(f"world model of run {args.model_run} ({config.method})")
        for run_id, row in report["runs"].items():
            print(f"  run {run_id} ({row['method']}, {row['trajectories']} explored): realised Σc {row['realised_change_mean']:.1f}, "
                  f"imagined {row['imagined_change_mean']:.1f} (pearson {row['imagined']['pearson']:.2f}, spearman "
                  f"{row['imagined']['spearman']:.2f}), filtered {row['filtered_change_mean']:.1f} (pearson "
                  f"{row['filtered']['pearson']:.2f}, spearman {row['filtered']['spearman']:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
