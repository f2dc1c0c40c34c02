"""``alan explore``: one exploration run (Algorithm 1) into the store, with a progress bar."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from core.catalog import catalog


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "explore",
        help="run one exploration method in a kitchen and store its trajectories",
        description="Explore with one method (random phase first, then the method), writing every "
        "trajectory, metric and checkpoint to the lab's store. --resume RUN continues a stopped run.",
    )
    offered = catalog()
    parser.add_argument("--kitchen", default="kitchen1", choices=offered.kitchen_names)
    parser.add_argument("--target", default="cabinet", help=", ".join(
        f"{'|'.join(targets)} ({kitchen})" for kitchen, targets in offered.targets.items()))
    parser.add_argument("--method", default="alan", choices=offered.method_names)
    parser.add_argument("--preset", default="small", choices=offered.preset_names)
    parser.add_argument(
        "--trajectories", type=int, default=None, help="total trajectories, random phase included (preset's otherwise)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--device", default=None, help="torch device (CUDA when present, CPU otherwise)")
    parser.add_argument("--compile", action="store_true",
                        help="compile the planner's imagined rollouts with torch.compile (about 1.2x faster CEM on "
                        "CPU; needs a C++ compiler; up to a minute on the first plan)")
    parser.add_argument("--name", default="", help="a name for the run")
    parser.add_argument("--resume", type=int, default=None, metavar="RUN", help="resume run RUN from its checkpoint")
    parser.add_argument("--json", action="store_true", help="print the run's summary as one JSON object")
    parser.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from core.explore import explore_config, run_exploration
    from core.explore.checkpoint import load_config, run_dir
    from core.types import Cancelled
    from server.lab import open_database
    from server.settings import Settings
    from storage import crud
    from storage.db import session_factory
    from storage.store import TrajectoryStore

    if args.compile:
        from core.planning import can_compile

        if not can_compile(args.device or "cpu"):
            print("alan explore: --compile needs a C++ compiler for torch.compile on CPU (g++ was not found)",
                  file=sys.stderr)
            return 2
    settings = Settings.from_env()
    engine = open_database(settings)
    sessions = session_factory(engine)
    store = TrajectoryStore(engine)
    if args.resume is not None:
        run_id = args.resume
        config = load_config(run_dir(settings.data_dir, run_id))
    else:
        config = explore_config(
            args.preset, args.kitchen, args.target, args.method, seed=args.seed,
            trajectories=args.trajectories, device=args.device, compile_planner=args.compile,
        )
        with sessions() as session:
            run = crud.create_run(session, kitchen=config.kitchen, target=config.target, method=config.method,
                                  preset=config.preset, seed=config.seed, config=config.to_dict(), name=args.name)
            run_id = run.id
    total = config.schedule.total_trajectories
    title = f"run {run_id} {config.method} {config.target}"
    bar = tqdm(total=total, desc=title, unit="traj", file=sys.stderr, dynamic_ncols=True)

    def progress(event: dict[str, Any]) -> None:
        kind = event.get("kind")
        if kind in ("start", "trajectory", "finished"):
            bar.n = event["done"]
            bar.set_description_str(title, refresh=False)
            if kind == "trajectory":
                metrics = event["metrics"]
                bar.set_postfix(successes=int(metrics["explore/successes"]),
                                change=f"{metrics['explore/change_sum']:.0f}", phase=event["phase"], refresh=False)
                with sessions() as session:
                    crud.update_run(session, run_id, progress=event["done"] / total)
            bar.refresh()
        elif kind == "status":
            bar.set_description_str(f"{title}: {event['message']}")
        elif kind == "train" and "loss/world_model" in event["metrics"]:
            bar.set_description_str(f"{title} loss {event['metrics']['loss/world_model']:.1f}")
        elif kind == "checkpoint":
            # One row per step: the checkpoint file is rewritten in place, a repeat at a step adds nothing.
            with sessions() as session:
                latest = crud.latest_checkpoint(session, run_id)
                if latest is None or latest.step < event["step"]:
                    crud.add_checkpoint(session, run_id, event["step"], event["path"], event["metrics"])

    def record_metrics(step: int, values: dict[str, float]) -> None:
        # The Metric table holds numbers only; a diverged (NaN) loss still shows in the progress events.
        finite = {name: value for name, value in values.items() if math.isfinite(value)}
        with sessions() as session:
            crud.log_metrics(session, run_id, step, finite)

    with sessions() as session:
        crud.update_run(session, run_id, status="running")
    try:
        summary = run_exploration(config, store, run_id, data_dir=settings.data_dir, progress=progress,
                                  metrics=record_metrics)
    except (Cancelled, KeyboardInterrupt):
        bar.close()
        with sessions() as session:
            crud.update_run(session, run_id, status="stopped")
        print(f"run {run_id} stopped; resume with: alan explore --resume {run_id}", file=sys.stderr)
        return 130
    except Exception as error:
        bar.close()
        with sessions() as session:
            crud.update_run(session, run_id, status="failed", error=repr(error))
        raise
    bar.close()
    with sessions() as session:
        crud.update_run(session, run_id, status="finished", progress=1.0)
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(f"run {run_id}: {summary['stored']} trajectories stored, {summary['updates']} updates, "
              f"{summary['successes']} oracle successes", file=sys.stderr)
    return 0
