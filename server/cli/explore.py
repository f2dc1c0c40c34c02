"""``alan explore``: one exploration run (Algorithm 1) into the store (``server.services.exploration``), with a
progress bar."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from core.catalog import catalog

if TYPE_CHECKING:
    from sqlalchemy.orm import Session, sessionmaker

    from core.explore import ExploreConfig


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
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config field of the preset, e.g. planner.weights.normalize=true or "
                        "schedule.synchronous=true (repeatable; the value is JSON; saved with the run)")
    parser.add_argument("--name", default="", help="a name for the run")
    parser.add_argument("--resume", type=int, default=None, metavar="RUN", help="resume run RUN from its checkpoint")
    parser.add_argument("--robots", type=int, default=None, metavar="N",
                        help="sample with N robots (Ray actors, each its own kitchen and seed) feeding one trainer "
                        "here through the store; a new run only")
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help="with --robots: the Ray cluster to run them on (as `ray start --head` prints it, or "
                        "auto); a local cluster otherwise")
    parser.add_argument("--json", action="store_true", help="print the run's summary as one JSON object")
    parser.set_defaults(handler=_handle)


def _fleet(args: argparse.Namespace) -> Any:
    """The fleet ``--robots`` asks for (None without it)."""
    from server.services.cluster import RayCluster
    from server.services.fleet import Fleet

    if args.robots is None:
        if args.ray is not None:
            raise SystemExit("alan explore: --ray runs a fleet's robots; give --robots N")
        return None
    if args.robots < 1 or args.resume is not None:
        raise SystemExit("alan explore: --robots needs N >= 1 and a new run (a fleet run is not resumed)")
    return Fleet(RayCluster(address=args.ray), args.robots)


def _handle(args: argparse.Namespace) -> int:
    from core.types import Cancelled
    from server.cli._stopping import StopOnSignal
    from server.lab import opened_database
    from server.services.exploration import explore_run
    from server.settings import Settings
    from storage.db import session_factory
    from storage.store import TrajectoryStore

    if args.compile and not _can_compile(args.device):
        print("alan explore: --compile needs a C++ compiler for torch.compile on CPU (g++ was not found)",
              file=sys.stderr)
        return 2
    fleet = _fleet(args)
    if args.resume is not None and args.settings:
        print("alan explore: --set applies to a new run; a resumed run keeps the config it was started with",
              file=sys.stderr)
        return 2
    try:
        overlay = _overlay(args.settings)
    except (ValueError, KeyError, AssertionError, TypeError) as error:
        print(f"alan explore: {error}", file=sys.stderr)
        return 2
    settings = Settings.from_env()
    with opened_database(settings) as engine:
        sessions = session_factory(engine)
        run_id, config = _run_to_explore(args, settings.data_dir, sessions, overlay)
        bar = _Bar(f"run {run_id} {config.method} {config.target}", config.schedule.total_trajectories)
        try:
            with StopOnSignal(f"run {run_id}") as stop:
                summary = explore_run(sessions, TrajectoryStore(engine), settings.data_dir, run_id, config,
                                      progress=bar.progress, should_stop=stop, record_checkpoints=True,
                                      fleet=fleet)
        except (Cancelled, KeyboardInterrupt):
            print(f"run {run_id} stopped; resume with: alan explore --resume {run_id}", file=sys.stderr)
            return 130
        finally:
            bar.close()
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(f"run {run_id}: {summary['stored']} trajectories stored, {summary['updates']} updates, "
              f"{summary['successes']} oracle successes", file=sys.stderr)
        if fleet is not None:
            print(f"robots {summary['robots']}: {summary['trajectories_per_minute']:.1f} trajectories per minute, "
                  f"{summary['update_ratio']} updates per explored trajectory while sampling "
                  f"(configured {summary['configured_update_ratio']})", file=sys.stderr)
    return 0


def _can_compile(device: str | None) -> bool:
    from core.planning import can_compile

    return can_compile(device or "cpu")


def _overlay(assignments: list[str]) -> dict[str, Any]:
    """The ``--set`` overlay, checked by resolving it on the default preset (an invalid value fails here,
    before a run is created)."""
    from core.explore import resolve
    from core.explore.presets import parse_settings

    overlay = parse_settings(assignments)
    try:
        resolve("paper", **overlay)
    except (AssertionError, TypeError, ValueError) as error:
        raise ValueError(f"--set {' '.join(assignments)}: the config rejects this value ({error})") from None
    return overlay


def _run_to_explore(args: argparse.Namespace, data_dir: Path, sessions: sessionmaker[Session],
                    overlay: dict[str, Any] | None = None) -> tuple[int, ExploreConfig]:
    """(run id, config): the run to resume with its saved config, or a new run from the preset."""
    from core.explore import explore_config
    from core.explore.checkpoint import load_config, run_dir
    from server.services.runs import create_run

    if args.resume is not None:
        return args.resume, load_config(run_dir(data_dir, args.resume))
    config = explore_config(
        args.preset, args.kitchen, args.target, args.method, seed=args.seed,
        trajectories=args.trajectories, device=args.device, compile_planner=args.compile, settings=overlay,
    )
    with sessions() as session:
        return create_run(session, config.to_dict(), args.name).id, config


class _Bar:
    """The run's trajectories as a bar on stderr, its postfix the latest successes, change and phase."""

    def __init__(self, title: str, total: int) -> None:
        from tqdm import tqdm

        self.title = title
        self.bar = tqdm(total=total, desc=title, unit="traj", file=sys.stderr, dynamic_ncols=True)

    def progress(self, event: dict[str, Any]) -> None:
        kind, bar, title = event.get("kind"), self.bar, self.title
        if kind in ("start", "trajectory", "finished"):
            bar.n = event["done"]
            bar.set_description_str(title, refresh=False)
            if kind == "trajectory":
                metrics = event["metrics"]
                bar.set_postfix(successes=int(metrics["explore/successes"]),
                                change=f"{metrics['explore/change_sum']:.0f}", phase=event["phase"], refresh=False)
            bar.refresh()
        elif kind == "status":
            bar.set_description_str(f"{title}: {event['message']}")
        elif kind == "train" and "loss/world_model" in event["metrics"]:
            bar.set_description_str(f"{title} loss {event['metrics']['loss/world_model']:.1f}")

    def close(self) -> None:
        self.bar.close()
