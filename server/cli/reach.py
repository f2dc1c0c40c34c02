"""``alan reach --goal G --run R``: zero-shot goal reaching (10 trials) into the store, through
``server.services.reach`` as the server's reach job does, with progress bars; ``--table`` prints Table I."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import sqlalchemy as sa
    from sqlalchemy.orm import Session, sessionmaker

    from server.settings import Settings

FEATURE_CHOICES_HELP = ("goal features phi: change (default, f_c from the start frame), tcn (trained per kitchen), "
                        "world_model, pixels, or a plugged-in one")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reach",
        help="reach a goal image zero-shot with a run's exploration data (10 trials)",
        description="Retrieve the run's trajectories nearest to the goal (Eq. gc-policy), refine each of the "
        "top 2 with CEM in the run's world model and execute it 5 times; every trial is stored as a "
        "trajectory with its GoalTrial row. --goal is a goal id, a path to an image (stored as an uploaded "
        "goal), or 'capture' (the scripted expert puts the run's target in its goal state). --table prints "
        "the stored results per method x object (the paper's Table I).",
    )
    parser.add_argument("--goal", help="goal id, image path, or 'capture'")
    parser.add_argument("--run", type=int, help="exploration run id whose data and world model to use")
    parser.add_argument("--features", default="change", help=FEATURE_CHOICES_HELP)
    parser.add_argument("--top", type=int, default=2, help="retrieved trajectories to execute")
    parser.add_argument("--executions", type=int, default=5, help="executions of each retrieved trajectory")
    parser.add_argument("--candidates", type=int, default=None, help="CEM candidates (the run's planner budget otherwise)")
    parser.add_argument("--iterations", type=int, default=None, help="CEM iterations (the run's otherwise)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--device", default=None, help="torch device (CUDA when present, CPU otherwise)")
    parser.add_argument("--replace", action="store_true", help="replace earlier trials of this goal with this run")
    parser.add_argument("--table", action="store_true", help="print the success table of all stored trials and exit")
    parser.add_argument("--json", action="store_true", help="print the summary (or the table) as one JSON object")
    parser.set_defaults(handler=_handle)


def _store_goal(sessions: sessionmaker[Session], data_dir: Path, spec: str, run_id: int, seed: int) -> int:
    """Store the goal named on the command line and return its id (a number is taken as an id)."""
    from core.explore.checkpoint import load_config, run_dir
    from server.services.goal_intake import capture, store_image

    if spec.isdigit():
        return int(spec)
    config = load_config(run_dir(data_dir, run_id))
    size = config.env.image_size
    with sessions() as session:
        if spec == "capture":
            goal = capture(session, config.kitchen, config.target, size, seed,
                                name=f"{config.target} (captured) seed {seed}")
            print(f"captured goal {goal.id}: {goal.name}", file=sys.stderr)
            return goal.id
        path = Path(spec)
        if not path.is_file():
            raise SystemExit(f"--goal {spec!r} is neither a goal id, 'capture', nor an image file")
        goal = store_image(session, path.read_bytes(), config.kitchen, config.target, size, path.name)
        print(f"stored {path} as uploaded goal {goal.id}", file=sys.stderr)
        return goal.id


def _print_table(sessions: sessionmaker[Session], as_json: bool) -> int:
    from core.goals import format_table
    from server.services.reach import stored_table

    with sessions() as session:
        table = stored_table(session)
    if as_json:
        print(json.dumps({method: {target: {"rate": cell.rate, "successes": cell.successes, "judged": cell.judged,
                                            "trials": cell.trials} for target, cell in cells.items()}
                          for method, cells in table.items()}, sort_keys=True))
    else:
        print(format_table(table))
    return 0


class _Bars:
    """A bar for goal-feature training and one for the trials, made when their first event arrives."""

    def __init__(self, trials_title: str) -> None:
        self.trials_title = trials_title
        self.bars: dict[str, Any] = {}

    def bar(self, kind: str, total: int, desc: str) -> Any:
        from tqdm import tqdm

        if kind not in self.bars:
            self.bars[kind] = tqdm(total=total, desc=desc, file=sys.stderr, dynamic_ncols=True)
        return self.bars[kind]

    def progress(self, event: dict[str, Any]) -> None:
        kind = event.get("kind")
        if kind == "features":
            features = self.bar("features", event["total"], "training goal features")
            features.n = event["done"]
            features.set_postfix(loss=f"{event['metrics']['loss/tcn']:.3f}", refresh=True)
        elif kind == "retrieved":
            matches = ", ".join(f"#{m['index']} step {m['step']} (d={m['distance']:.3f})" for m in event["matches"])
            print(f"retrieved ({event['features']}): {matches}", file=sys.stderr)
        elif kind == "trial":
            trials = self.bar("trials", event["total"], self.trials_title)
            trials.n = event["done"]
            trials.set_postfix(success=event["success"], event=event["event"], refresh=True)
        elif kind == "status":
            print(event["message"], file=sys.stderr)

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()


def _handle(args: argparse.Namespace) -> int:
    from server.lab import opened_database
    from server.settings import Settings

    settings = Settings.from_env()
    with opened_database(settings) as engine:
        return _reach(args, settings, engine)


def _reach(args: argparse.Namespace, settings: Settings, engine: sa.Engine) -> int:
    from core.goals import ReachConfig
    from core.runtime import configure_threads
    from core.types import Cancelled
    from server.errors import DomainError
    from server.services.reach import reach_stored_goal
    from storage.db import session_factory

    if args.table:
        return _print_table(session_factory(engine, read_only=True), args.json)
    if args.goal is None or args.run is None:
        raise SystemExit("alan reach needs --goal and --run (or --table)")
    configure_threads()
    try:
        goal_id = _store_goal(session_factory(engine), settings.data_dir, args.goal, args.run, args.seed)
    except (ValueError, FileNotFoundError, DomainError) as error:
        raise SystemExit(f"cannot use --goal {args.goal!r} with run {args.run}: {error}") from error
    config = ReachConfig(top_trajectories=args.top, executions=args.executions, features=args.features,
                         candidates=args.candidates, iterations=args.iterations, seed=args.seed)
    bars = _Bars(f"goal {goal_id} run {args.run}")
    try:
        summary = reach_stored_goal(engine, settings.data_dir, goal_id, args.run, config, bars.progress,
                                    device=args.device, replace=args.replace)
    except (Cancelled, KeyboardInterrupt):
        print("reaching stopped; finished trials are stored", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(str(error)) from error
    finally:
        bars.close()
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        rate = summary["success_rate"]
        print(f"goal {goal_id} with run {args.run} ({summary['method']}, {summary['target']}): "
              f"{summary['trials']} trials, success rate {'unjudged (label the trials)' if rate is None else rate}",
              file=sys.stderr)
    return 0
