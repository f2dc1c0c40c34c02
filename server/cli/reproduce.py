"""``alan reproduce``: the paper's exploration figure and goal table from runs in the lab's store, resumable
(``server.services.reproduce``, which the server's "reproduce" job runs too), with progress bars."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from core.catalog import catalog
from core.goals.results import TARGET_ORDER


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        help="explore every object x method x seed, reach each object's goal, write the figure and the table",
        description="For each (object, method, seed): an exploration run (as alan explore), then zero-shot "
        "reaching of the object's captured goal (as alan reach, 10 trials). Writes into --out the "
        "exploration figure (cumulative oracle coincidental successes against explored trajectories, one "
        "panel per object, mean and bootstrap 90 % band over seeds), the goal table (Markdown and CSV, Table I's "
        "shape) and raw CSVs. Runs live in the lab's store (visible in the dashboard); --out/manifest.json "
        "records them, so a second invocation skips what has finished and resumes what has not.",
    )
    offered = catalog()
    parser.add_argument("--preset", default="small", choices=offered.preset_names)
    parser.add_argument("--out", required=True, help="output folder (figure, tables, CSVs, manifest)")
    parser.add_argument("--targets", nargs="+", default=list(TARGET_ORDER), help="objects (default: all six)")
    parser.add_argument("--methods", nargs="+", default=list(offered.method_names),
                        choices=offered.method_names)
    parser.add_argument("--seeds", type=int, default=2, help="seeds per object and method (0 .. N-1, or from --first-seed)")
    parser.add_argument("--first-seed", type=int, default=0, metavar="K",
                        help="the first seed: seeds K .. K+N-1 (a slice of a grid, its runs keyed by their seeds)")
    parser.add_argument("--trajectories", type=int, default=None, help="total trajectories per run (preset's)")
    parser.add_argument("--features", default="change",
                        help="goal features phi for reaching (change, the default; tcn, world_model, pixels)")
    parser.add_argument("--device", default=None, help="torch device (CUDA when present, CPU otherwise)")
    parser.add_argument("--no-reach", dest="reach", action="store_false",
                        help="explore only: no goal reaching, no goal table")
    parser.add_argument("--results", type=Path, default=None,
                        help="a results CSV (docs/results/exploration.csv) that gets one row per explored run, "
                        "from the store, as each run finishes; rows of other runs are kept")
    parser.add_argument("--goal-results", type=Path, default=None,
                        help="a goal results CSV (docs/results/goals.csv) that gets one row per run's goal trials, "
                        "from the store, as each run's reaching finishes; rows of other runs are kept")
    parser.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                        help="explore each run as a Ray task: on the cluster at ADDRESS (as `ray start --head` "
                        "prints it, or auto), or on a local cluster when no ADDRESS is given; the tasks write to "
                        "the store ALAN_DB_URL names and keep checkpoints under ALAN_DATA, which every worker "
                        "must reach (docs/scale.md)")
    parser.add_argument("--ray-cpus", type=int, default=None, metavar="N",
                        help="the local cluster's CPUs (default: all); without ADDRESS only")
    parser.add_argument("--cpus-per-run", type=float, default=1.0, help="each Ray task's CPU request (default 1)")
    parser.add_argument("--max-in-flight", type=int, default=None, metavar="N",
                        help="Ray tasks submitted and not finished at once (default: as many as the cluster runs)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.set_defaults(handler=_handle)


def _cluster(args: argparse.Namespace) -> Any:
    """The Ray cluster ``--ray`` names (None without it)."""
    from server.services.cluster import RayCluster

    if args.ray is None:
        return None
    if args.ray and args.ray_cpus is not None:
        raise SystemExit("alan reproduce: --ray-cpus sizes a local cluster; a cluster at an address has its own")
    try:
        return RayCluster(address=args.ray or None, local_cpus=args.ray_cpus, cpus=args.cpus_per_run,
                          max_in_flight=args.max_in_flight)
    except AssertionError as error:
        raise SystemExit(f"alan reproduce: {error}") from error


def _config(args: argparse.Namespace) -> Any:
    from core.reproduce import ReproduceConfig

    try:
        return ReproduceConfig(preset=args.preset, targets=tuple(args.targets), methods=tuple(args.methods),
                               seeds=args.seeds, first_seed=args.first_seed, trajectories=args.trajectories, features=args.features,
                               device=args.device, reach=args.reach)
    except (AssertionError, KeyError) as error:
        raise SystemExit(f"alan reproduce: {error}") from error


class _Bars:
    """One bar over the reproduction's stages, and one (left behind when done) for the current run's
    trajectories, trials or goal-feature training."""

    def __init__(self, stages: int) -> None:
        from tqdm import tqdm

        self.tqdm = tqdm
        self.overall = tqdm(total=stages, desc="reproduce", unit="stage", file=sys.stderr, dynamic_ncols=True)
        self.current: dict[str, Any] = {}

    def stage(self, event: dict[str, Any]) -> None:
        self.overall.n = event["done"]
        if "run" in event:
            self.overall.set_postfix(run=event["run"], stage=event["stage"], skipped=event["skipped"], refresh=False)
        self.overall.refresh()

    def run(self, event: dict[str, Any]) -> None:
        kind = event.get("kind")
        if kind not in ("start", "trajectory", "trial", "features"):
            return
        what = {"trial": "trials", "features": "goal features"}.get(kind, "trajectories")
        label = f"{event['run']} {what}"
        if self.current.get("label") != label:
            if "bar" in self.current:
                self.current["bar"].close()
            self.current.update(label=label, bar=self.tqdm(total=event["total"], desc=label, file=sys.stderr,
                                                           leave=False, dynamic_ncols=True))
        self.current["bar"].n = event["done"]
        self.current["bar"].refresh()

    def close(self) -> None:
        if "bar" in self.current:
            self.current["bar"].close()
        self.overall.close()


def _handle(args: argparse.Namespace) -> int:
    from core.runtime import configure_threads
    from core.types import Cancelled
    from server.cli._stopping import StopOnSignal
    from server.lab import opened_database
    from server.services.ray_grid import CellsFailed
    from server.services.reproduce import run_reproduction
    from server.settings import Settings

    config = _config(args)
    cluster = _cluster(args)
    configure_threads()
    settings = Settings.from_env()
    bars = _Bars((2 if config.reach else 1) * len(config.keys()))
    try:
        with opened_database(settings) as engine, StopOnSignal("the reproduction") as stop:
            summary = run_reproduction(engine, settings.data_dir, config, Path(args.out), bars.stage, bars.run,
                                       should_stop=stop, results=args.results, goal_results=args.goal_results,
                                       cluster=cluster)
    except (Cancelled, KeyboardInterrupt):
        print("reproduction stopped; run the same command again to continue", file=sys.stderr)
        return 130
    except (ValueError, CellsFailed) as error:
        raise SystemExit(str(error)) from error
    finally:
        bars.close()
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(f"wrote {', '.join(summary['files'].values())}", file=sys.stderr)
    return 0
