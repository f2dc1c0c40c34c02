"""``alan reproduce``: the paper's exploration figure and goal table from runs in the lab's store, resumable;
``run_reproduction`` is what the server's "reproduce" job runs too."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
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
        "panel per object, mean and min-max band over seeds), the goal table (Markdown and CSV, Table I's "
        "shape) and raw CSVs. Runs live in the lab's store (visible in the dashboard); --out/manifest.json "
        "records them, so a second invocation skips what has finished and resumes what has not.",
    )
    offered = catalog()
    parser.add_argument("--preset", default="small", choices=offered.preset_names)
    parser.add_argument("--out", required=True, help="output folder (figure, tables, CSVs, manifest)")
    parser.add_argument("--targets", nargs="+", default=list(TARGET_ORDER), help="objects (default: all six)")
    parser.add_argument("--methods", nargs="+", default=list(offered.method_names),
                        choices=offered.method_names)
    parser.add_argument("--seeds", type=int, default=2, help="seeds per object and method (0 .. N-1)")
    parser.add_argument("--trajectories", type=int, default=None, help="total trajectories per run (preset's)")
    parser.add_argument("--features", default="tcn", help="goal features phi for reaching (tcn, world_model, pixels)")
    parser.add_argument("--device", default=None, help="torch device (CUDA when present, CPU otherwise)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.set_defaults(handler=_handle)


Progress = Callable[[dict[str, Any]], None]


def _goal_for(engine: Any, target: str, image_size: int) -> int:
    """Capture ``target``'s goal with the scripted expert (first seed that reaches it) and store it."""
    from core.goals import capture_goal, encode_png
    from core.reproduce import kitchen_of
    from storage import crud
    from storage.db import session_factory

    failures = []
    for seed in range(3):
        try:
            captured = capture_goal(kitchen_of(target), target, image_size=image_size, seed=seed)
        except RuntimeError as error:
            failures.append(str(error))
            continue
        with session_factory(engine)() as session:
            return crud.create_goal(session, kitchen=kitchen_of(target), target=target, source="captured",
                                    image_png=encode_png(captured.goal.image), name=f"{target} (reproduce)",
                                    object_state=captured.goal.object_state.tolist(),
                                    sim_state=captured.sim_state.astype("float64").tobytes()).id
    raise RuntimeError(f"no goal for {target}: {'; '.join(failures)}")


def _explore(engine: Any, data_dir: Path, store: Any, key: Any, run_id: int, envs: dict, run_progress: Progress,
             should_stop: Callable[[], bool] | None) -> None:
    """Explore (or resume) run ``run_id`` to its total, keeping its status and metrics in the store."""
    from core.explore import ExploreConfig, run_exploration
    from core.kitchen import AlanKitchenEnv
    from core.types import Cancelled
    from storage import crud
    from storage.db import session_factory

    sessions = session_factory(engine)
    with sessions() as session:
        config = ExploreConfig.from_dict(crud.get_run(session, run_id).config)
        crud.update_run(session, run_id, status="running")
    shape = (config.kitchen, config.target, config.env.image_size, config.env.episode_length, config.env.reset_mode)
    if shape not in envs:
        envs[shape] = AlanKitchenEnv(kitchen=config.kitchen, target=config.target, image_size=config.env.image_size,
                                     episode_length=config.env.episode_length, reset_mode=config.env.reset_mode)

    def metrics(step: int, values: dict[str, float]) -> None:
        with sessions() as session:
            crud.log_metrics(session, run_id, step, values)

    def progress(event: dict[str, Any]) -> None:
        if event.get("kind") == "trajectory":
            with sessions() as session:
                crud.update_run(session, run_id, progress=event["done"] / event["total"])
        run_progress({**event, "run": key.name, "run_id": run_id})

    try:
        run_exploration(config, store, run_id, data_dir=data_dir, progress=progress, should_stop=should_stop,
                        metrics=metrics, env=envs[shape])
    except Cancelled:
        with sessions() as session:
            crud.update_run(session, run_id, status="stopped")
        raise
    except BaseException as error:
        with sessions() as session:
            crud.update_run(session, run_id, status="failed", error=repr(error))
        raise
    with sessions() as session:
        crud.update_run(session, run_id, status="finished", progress=1.0)


def _records(engine: Any, config: Any, manifest: Any) -> tuple[list, list]:
    """The report's records of every run in the manifest, read back from the store."""
    from core.reproduce import ExplorationRecord, GoalTrialRecord
    from storage import crud
    from storage.crud import TrajectoryFilter
    from storage.db import session_factory

    exploration, trials = [], []
    with session_factory(engine, read_only=True)() as session:
        for key in config.keys():
            entry = manifest.runs.get(key.name)
            if entry is None or not entry.explored:
                continue
            count = crud.count_trajectories(session, TrajectoryFilter(run_id=entry.run_id))
            for row in crud.list_trajectory_summaries(session, TrajectoryFilter(run_id=entry.run_id), limit=count):
                exploration.append(ExplorationRecord(key.target, key.method, key.seed, entry.run_id, row.index,
                                                     row.phase, bool(row.success)))
            goal_id = manifest.goals.get(key.target)
            if goal_id is None or not entry.reached:
                continue
            for trial in crud.list_goal_trials(session, goal_id=goal_id, run_id=entry.run_id):
                trials.append(GoalTrialRecord(key.target, key.method, key.seed, entry.run_id, goal_id, trial.trial,
                                              trial.oracle_success, trial.human_success, trial.distance))
    return exploration, trials


def run_reproduction(engine: Any, data_dir: Path, config: Any, out_dir: Path, progress: Progress | None = None,
                     run_progress: Progress | None = None, should_stop: Callable[[], bool] | None = None
                     ) -> dict[str, Any]:
    """Explore every run of ``config`` (a ``core.reproduce.ReproduceConfig``), reach each object's goal with
    each run, and write the report into ``out_dir``; what the manifest marks finished is skipped.

    ``progress`` gets {"kind": "reproduce", "stage", "run", "done", "total"} per finished stage of a run
    (exploration, then reaching: two units per run); ``run_progress`` gets the current run's own events
    (the loop's and reaching's) with its "run" name. Raises ``core.types.Cancelled`` once ``should_stop()``.
    """
    from core.explore import explore_config
    from core.goals import ReachConfig
    from core.reproduce import Manifest, write_report
    from core.reproduce.plan import RunEntry
    from server.cli.reach import reach_stored_goal
    from storage import crud
    from storage.db import session_factory
    from storage.store import TrajectoryStore

    emit = progress or (lambda event: None)
    inner = run_progress or (lambda event: None)
    out_dir = Path(out_dir)
    manifest = Manifest.open(out_dir, config)
    sessions = session_factory(engine)
    store = TrajectoryStore(engine)
    keys = config.keys()
    total, done = 2 * len(keys), 0
    envs: dict = {}

    def finished(stage: str, key: Any, skipped: bool) -> None:
        nonlocal done
        done += 1
        emit({"kind": "reproduce", "stage": stage, "run": key.name, "skipped": skipped, "done": done, "total": total})

    def known(entry: RunEntry | None) -> bool:
        with sessions() as session:
            return entry is not None and crud.get_run(session, entry.run_id) is not None

    emit({"kind": "reproduce", "stage": "start", "done": 0, "total": total})
    try:
        for key in keys:
            entry = manifest.runs.get(key.name)
            if known(entry) and entry.explored:
                finished("explore", key, skipped=True)
                continue
            if not known(entry):
                run_config = explore_config(config.preset, key.kitchen, key.target, key.method, seed=key.seed,
                                            trajectories=config.trajectories, device=config.device)
                with sessions() as session:
                    run_id = crud.create_run(session, kitchen=key.kitchen, target=key.target, method=key.method,
                                             preset=config.preset, seed=key.seed, config=run_config.to_dict(),
                                             name=f"reproduce {key.name}").id
                entry = manifest.runs[key.name] = RunEntry(run_id=run_id)
                manifest.save()
            _explore(engine, data_dir, store, key, entry.run_id, envs, inner, should_stop)
            entry.explored = True
            manifest.save()
            finished("explore", key, skipped=False)
    finally:
        for env in envs.values():
            env.close()

    for key in keys:
        entry = manifest.runs[key.name]
        if entry.reached:
            finished("reach", key, skipped=True)
            continue
        if key.target not in manifest.goals:
            with sessions() as session:
                size = crud.get_run(session, entry.run_id).config["env"]["image_size"]
            manifest.goals[key.target] = _goal_for(engine, key.target, size)
            manifest.save()
        reach = ReachConfig(features=config.features, seed=key.seed)
        reach_stored_goal(engine, data_dir, manifest.goals[key.target], entry.run_id, reach,
                          progress=lambda event, key=key: inner({**event, "run": key.name}),
                          should_stop=should_stop, device=config.device, replace=True)
        entry.reached = True
        manifest.save()
        finished("reach", key, skipped=False)

    exploration, trials = _records(engine, config, manifest)
    title = f"ALAN Lab reproduction, preset {config.preset}"
    paths = write_report(out_dir, exploration, trials, title=title)
    emit({"kind": "reproduce", "stage": "report", "done": total, "total": total})
    return {"out": str(out_dir), "runs": {name: entry.run_id for name, entry in manifest.runs.items()},
            "goals": dict(manifest.goals), "files": {name: str(path) for name, path in paths.items()},
            "trajectories": len(exploration), "trials": len(trials)}


def _handle(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from core.reproduce import ReproduceConfig
    from core.runtime import configure_threads
    from core.types import Cancelled
    from server.lab import open_database
    from server.settings import Settings

    try:
        config = ReproduceConfig(preset=args.preset, targets=tuple(args.targets), methods=tuple(args.methods),
                                 seeds=args.seeds, trajectories=args.trajectories, features=args.features,
                                 device=args.device)
    except (AssertionError, KeyError) as error:
        raise SystemExit(f"alan reproduce: {error}") from error
    configure_threads()
    settings = Settings.from_env()
    engine = open_database(settings)
    overall = tqdm(total=2 * len(config.keys()), desc="reproduce", unit="stage", file=sys.stderr, dynamic_ncols=True)
    current: dict[str, Any] = {}

    def progress(event: dict[str, Any]) -> None:
        overall.n = event["done"]
        if "run" in event:
            overall.set_postfix(run=event["run"], stage=event["stage"], skipped=event["skipped"], refresh=False)
        overall.refresh()

    def run_progress(event: dict[str, Any]) -> None:
        kind = event.get("kind")
        if kind not in ("start", "trajectory", "trial", "features"):
            return
        what = {"trial": "trials", "features": "goal features"}.get(kind, "trajectories")
        label = f"{event['run']} {what}"
        if current.get("label") != label:
            if "bar" in current:
                current["bar"].close()
            current.update(label=label, bar=tqdm(total=event["total"], desc=label, file=sys.stderr, leave=False,
                                                 dynamic_ncols=True))
        current["bar"].n = event["done"]
        current["bar"].refresh()

    try:
        summary = run_reproduction(engine, settings.data_dir, config, Path(args.out), progress, run_progress)
    except (Cancelled, KeyboardInterrupt):
        print("reproduction stopped; run the same command again to continue", file=sys.stderr)
        return 130
    except ValueError as error:
        raise SystemExit(str(error)) from error
    finally:
        if "bar" in current:
            current["bar"].close()
        overall.close()
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(f"wrote {', '.join(summary['files'].values())}", file=sys.stderr)
    return 0
