"""``alan reach --goal G --run R``: zero-shot goal reaching (10 trials) into the store; the storage wiring
(``reach_stored_goal``, ``StoreTrialSink``) that the server's reach job uses too."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

FEATURE_CHOICES_HELP = "goal features phi: tcn (default, trained per kitchen), world_model, pixels, or a plugged-in one"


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
    parser.add_argument("--features", default="tcn", help=FEATURE_CHOICES_HELP)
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


class StoreTrialSink:
    """``core.goals.TrialSink`` over the lab's store.

    Trials go into a companion run of the source run (same kitchen, target, method and preset, its
    config saying ``{"reach": {"source_run": R, "goal_id": G}}``), created on the first trial, so
    the exploration run's trajectory count, replay and resume never see goal-phase data. Each trial
    gets its GoalTrial row (run_id = the source run, whose method the results table reports).
    """

    def __init__(self, engine: Any, store: Any, total: int) -> None:
        from storage.db import session_factory

        self.sessions = session_factory(engine)
        self.store = store
        self.total = total
        self.reach_run_id: int | None = None

    def record(self, goal: Any, run: Any, result: Any) -> int:
        from storage import crud

        if self.reach_run_id is None:
            self.reach_run_id = self._create_reach_run(goal, run)
        trajectory_id = self.store.append(self.reach_run_id, result.trial, result.trajectory)
        with self.sessions() as session:
            crud.add_goal_trial(session, goal_id=goal.goal_id, run_id=run.run_id, trial=result.trial,
                                trajectory_id=trajectory_id, distance=result.match.distance,
                                oracle_success=result.oracle_success)
            crud.update_run(session, self.reach_run_id, progress=(result.trial + 1) / self.total)
        return trajectory_id

    def finish(self, status: str) -> None:
        """Mark the companion run ended (``finished``, ``stopped`` or ``failed``)."""
        from storage import crud

        if self.reach_run_id is not None:
            with self.sessions() as session:
                crud.update_run(session, self.reach_run_id, status=status)

    def _create_reach_run(self, goal: Any, run: Any) -> int:
        from storage import crud

        with self.sessions() as session:
            source = crud.get_run(session, run.run_id)
            reach = crud.create_run(
                session, kitchen=run.kitchen, target=run.target, method=run.method,
                preset=source.preset if source is not None else "", seed=run.seed,
                config={"reach": {"source_run": run.run_id, "goal_id": goal.goal_id}},
                name=f"reach goal {goal.goal_id} with run {run.run_id}",
            )
            crud.update_run(session, reach.id, status="running")
            return reach.id


def goal_spec_from_row(goal: Any, size: int) -> Any:
    """A stored Goal row -> ``core.goals.GoalSpec`` with its image at ``size`` x ``size``."""
    import numpy as np

    from core.goals import GoalSpec, decode_goal_image

    state = None if goal.object_state is None else np.asarray(goal.object_state, dtype=np.float32)
    return GoalSpec(image=decode_goal_image(goal.image_png, size), kitchen=goal.kitchen, target=goal.target,
                    source=goal.source, object_state=state, goal_id=goal.id, name=goal.name)


def reach_stored_goal(engine: Any, data_dir: Path, goal_id: int, run_id: int, config: Any = None,
                      progress: Any = None, should_stop: Any = None, device: str | None = None,
                      replace: bool = False) -> dict[str, Any]:
    """Reach stored goal ``goal_id`` with run ``run_id`` (its folder under ``data_dir``): load both, run
    ``core.goals.run_reach`` into the store. Raises ValueError when the goal belongs to another kitchen or already has trials with this
    run (unless ``replace``, which deletes those trial rows first), FileNotFoundError when the run has
    no checkpoint yet."""
    import sqlalchemy as sa

    from core.goals import ReachConfig, load_run_context, run_reach
    from core.types import Cancelled
    from storage import crud
    from storage.db import session_factory
    from storage.models import GoalTrial
    from storage.store import TrajectoryStore

    sessions = session_factory(engine)
    store = TrajectoryStore(engine)
    with sessions() as session:
        goal_row = crud.get_goal(session, goal_id)
        if goal_row is None:
            raise ValueError(f"no goal {goal_id}")
        earlier = crud.list_goal_trials(session, goal_id=goal_id, run_id=run_id)
        if earlier and not replace:
            raise ValueError(f"goal {goal_id} already has {len(earlier)} trials with run {run_id}; pass replace")
        if earlier:
            session.execute(sa.delete(GoalTrial).where(GoalTrial.goal_id == goal_id, GoalTrial.run_id == run_id))
            session.commit()
    run = load_run_context(run_id, store, data_dir=data_dir, device=device, progress=progress)
    if goal_row.kitchen != run.kitchen:
        raise ValueError(f"goal {goal_id} is in {goal_row.kitchen}, run {run_id} explored {run.kitchen}")
    goal = goal_spec_from_row(goal_row, run.trajectories[0][1].frames.shape[1] if run.trajectories else 128)
    config = config or ReachConfig()
    sink = StoreTrialSink(engine, store, config.trials)
    try:
        summary = run_reach(goal, run, sink, config, progress, should_stop)
    except Cancelled:
        sink.finish("stopped")
        raise
    except BaseException:
        sink.finish("failed")
        raise
    sink.finish("finished")
    summary["reach_run_id"] = sink.reach_run_id
    return summary


def stored_table(session: Any) -> dict[str, Any]:
    """Table I over every stored trial: {method: {target: Cell}} (human labels override the oracle)."""
    import sqlalchemy as sa

    from core.goals import TrialRecord, success_table
    from storage.models import Goal, GoalTrial, Run

    rows = session.execute(
        sa.select(Run.method, Goal.target, GoalTrial.oracle_success, GoalTrial.human_success)
        .join(Run, GoalTrial.run_id == Run.id).join(Goal, GoalTrial.goal_id == Goal.id)
    ).all()
    return success_table(TrialRecord(*row) for row in rows)


def create_uploaded_goal(session: Any, data: bytes, kitchen: str, target: str, size: int, name: str = "") -> Any:
    """Validate an uploaded image (``core.goals.decode_goal_image``: ValueError with the reason when it
    is not usable), resize it to ``size`` and store it as an uploaded Goal row."""
    from core.goals import decode_goal_image, encode_png
    from storage import crud

    image = decode_goal_image(data, size)
    return crud.create_goal(session, kitchen=kitchen, target=target, source="uploaded", image_png=encode_png(image),
                            name=name)


def create_captured_goal(session: Any, kitchen: str, target: str, size: int, seed: int = 0) -> Any:
    """Capture a goal with the scripted expert (``core.goals.capture_goal``) and store it with its object
    state and simulator snapshot; RuntimeError when the expert does not get there."""
    from core.goals import capture_goal, encode_png
    from storage import crud

    captured = capture_goal(kitchen, target, image_size=size, seed=seed)
    return crud.create_goal(session, kitchen=kitchen, target=target, source="captured",
                            image_png=encode_png(captured.goal.image), name=f"{captured.goal.name} seed {seed}",
                            object_state=captured.goal.object_state.tolist(),
                            sim_state=captured.sim_state.astype("float64").tobytes())


def _store_goal(engine: Any, data_dir: Path, spec: str, run_id: int, seed: int) -> int:
    """Store the goal named on the command line and return its id (a number is taken as an id)."""
    from core.explore.checkpoint import load_config, run_dir
    from storage.db import session_factory

    if spec.isdigit():
        return int(spec)
    config = load_config(run_dir(data_dir, run_id))
    size = config.env.image_size
    with session_factory(engine)() as session:
        if spec == "capture":
            goal = create_captured_goal(session, config.kitchen, config.target, size, seed)
            print(f"captured goal {goal.id}: {goal.name}", file=sys.stderr)
            return goal.id
        path = Path(spec)
        if not path.is_file():
            raise SystemExit(f"--goal {spec!r} is neither a goal id, 'capture', nor an image file")
        goal = create_uploaded_goal(session, path.read_bytes(), config.kitchen, config.target, size, path.name)
        print(f"stored {path} as uploaded goal {goal.id}", file=sys.stderr)
        return goal.id


def _print_table(engine: Any, as_json: bool) -> int:
    from core.goals import format_table
    from storage.db import session_factory

    with session_factory(engine, read_only=True)() as session:
        table = stored_table(session)
    if as_json:
        print(json.dumps({method: {target: {"rate": cell.rate, "successes": cell.successes, "judged": cell.judged,
                                            "trials": cell.trials} for target, cell in cells.items()}
                          for method, cells in table.items()}, sort_keys=True))
    else:
        print(format_table(table))
    return 0


def _handle(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from core.goals import ReachConfig
    from core.runtime import configure_threads
    from core.types import Cancelled
    from server.lab import open_database
    from server.settings import Settings

    settings = Settings.from_env()
    engine = open_database(settings)
    if args.table:
        return _print_table(engine, args.json)
    if args.goal is None or args.run is None:
        raise SystemExit("alan reach needs --goal and --run (or --table)")
    configure_threads()
    try:
        goal_id = _store_goal(engine, settings.data_dir, args.goal, args.run, args.seed)
    except (ValueError, FileNotFoundError, RuntimeError) as error:
        raise SystemExit(f"cannot use --goal {args.goal!r} with run {args.run}: {error}") from error
    config = ReachConfig(top_trajectories=args.top, executions=args.executions, features=args.features,
                         candidates=args.candidates, iterations=args.iterations, seed=args.seed)
    bars: dict[str, Any] = {}

    def bar(kind: str, total: int, desc: str) -> Any:
        if kind not in bars:
            bars[kind] = tqdm(total=total, desc=desc, file=sys.stderr, dynamic_ncols=True)
        return bars[kind]

    def progress(event: dict[str, Any]) -> None:
        kind = event.get("kind")
        if kind == "features":
            features = bar("features", event["total"], "training goal features")
            features.n = event["done"]
            features.set_postfix(loss=f"{event['metrics']['loss/tcn']:.3f}", refresh=True)
        elif kind == "retrieved":
            matches = ", ".join(f"#{m['index']} step {m['step']} (d={m['distance']:.3f})" for m in event["matches"])
            print(f"retrieved ({event['features']}): {matches}", file=sys.stderr)
        elif kind == "trial":
            trials = bar("trials", event["total"], f"goal {goal_id} run {args.run}")
            trials.n = event["done"]
            trials.set_postfix(success=event["success"], event=event["event"], refresh=True)
        elif kind == "status":
            print(event["message"], file=sys.stderr)

    try:
        summary = reach_stored_goal(engine, settings.data_dir, goal_id, args.run, config, progress, device=args.device,
                                    replace=args.replace)
    except (Cancelled, KeyboardInterrupt):
        print("reaching stopped; finished trials are stored", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(str(error)) from error
    finally:
        for open_bar in bars.values():
            open_bar.close()
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        rate = summary["success_rate"]
        print(f"goal {goal_id} with run {args.run} ({summary['method']}, {summary['target']}): "
              f"{summary['trials']} trials, success rate {'unjudged (label the trials)' if rate is None else rate}",
              file=sys.stderr)
    return 0
