"""Does a world model trained on one run's data predict another run's change? Trained here, from scratch.

``benchmarks/change_prediction.py`` scores a run's *final* world model; this trains world-model variants
on the stored trajectories of ``--train-run`` (every one, random phase included, sampled as the run's
trainer samples them at the ``paper`` preset: whole trajectories, drawn uniformly, ``batch_size`` a batch) and, every
``--eval-every`` updates, scores the explored trajectories of ``--test-runs`` and the training run's own
explored trajectories (the in-sample figure) with ``change_prediction.evaluate``: Spearman and Pearson
correlations of the imagined (open loop from x_0, the planner's view) and filtered change against the
realised Σ_t c_t. The runs should be development-seed runs; the evaluation seeds are for the grid.

Variants (``--variants``): ``base`` (the training run's world model config), ``start``
(``WorldModelConfig.change_from_start``: the change head reads s_0 beside s_t), ``patch`` (the 8x8 / 4 encoder
stem, ``WorldModelConfig.stem``, about 2.5 times cheaper an update at 128²) and ``start_patch`` (both).

    python -m benchmarks.model_transfer --data data/dev --train-run 1 --test-runs 3 --json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.change_prediction import evaluate
from benchmarks.model_probe import sample

VARIANTS = ("base", "start", "patch", "start_patch")


def transfer(data_dir: Path, train_run: int, test_runs: list[int], updates: int, eval_every: int,
             variants: list[str], seed: int = 0, progress: Callable[[str], None] = lambda message: None
             ) -> dict[str, Any]:
    from core.explore.checkpoint import load_config, run_dir
    from core.models import WorldModel
    from core.runtime import configure_threads
    from storage.db import make_engine
    from storage.store import TrajectoryStore

    configure_threads()
    config = load_config(run_dir(data_dir, train_run))
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    store = TrajectoryStore(engine)
    try:
        train_set = [store.load(train_run, index) for index in range(store.count(train_run))]
        tests = {run: [t for t in (store.load(run, index) for index in range(store.count(run))) if t.phase == "explore"]
                 for run in test_runs}
    finally:
        engine.dispose()
    own = [t for t in train_set if t.phase == "explore"]
    assert own and all(tests.values()), "the runs need explored trajectories"
    schedule = config.schedule
    progress(f"train run {train_run}: {len(train_set)} trajectories; test runs "
             + ", ".join(f"{run}: {len(items)}" for run, items in tests.items()))
    results: dict[str, Any] = {"train_run": train_run, "test_runs": test_runs, "updates": updates,
                               "train_config": config.to_dict(), "variants": {}}
    for variant in variants:
        torch.manual_seed(seed)
        model_config = config.world_model
        if variant in ("start", "start_patch"):
            model_config = dataclasses.replace(model_config, change_from_start=True)
        if variant in ("patch", "start_patch"):
            model_config = dataclasses.replace(model_config, stem="patch")
        model = WorldModel(model_config, "cpu")
        rng = np.random.default_rng([seed, 1])
        curve: list[dict[str, Any]] = []
        started = time.perf_counter()
        for update in range(1, updates + 1):
            model.update(sample(train_set, schedule.batch_size, rng))
            if update % eval_every == 0 or update == updates:
                model.eval()
                point: dict[str, Any] = {"updates": update, "seconds": time.perf_counter() - started,
                         "train": evaluate(model, own[-50:]),
                         "test": {str(run): evaluate(model, items) for run, items in tests.items()}}
                curve.append(point)
                model.train()
                progress(f"{variant} {update}: in-sample imagined spearman {point['train']['imagined']['spearman']:.2f}; "
                         + "; ".join(f"run {run} imagined {row['imagined']['spearman']:.2f} filtered "
                                     f"{row['filtered']['spearman']:.2f}" for run, row in point["test"].items()))
        results["variants"][variant] = curve
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, required=True, help="the lab's data directory (alan.db, runs/)")
    parser.add_argument("--train-run", type=int, required=True)
    parser.add_argument("--test-runs", type=int, nargs="+", required=True)
    parser.add_argument("--updates", type=int, default=1000)
    parser.add_argument("--eval-every", type=int, default=250)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = transfer(args.data, args.train_run, args.test_runs, args.updates, args.eval_every, args.variants,
                      args.seed, progress=lambda message: print(message, file=sys.stderr, flush=True))
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
