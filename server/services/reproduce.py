"""Reproductions: every (object, method, seed) explored, each object's goal reached, the figure and the goal
table written; resumable through the output folder's manifest. ``alan reproduce`` and the "reproduce" job
call it.

core is imported where it is used: it brings torch and MuJoCo, which the app does not load until a job
needs them.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeGuard

import sqlalchemy as sa

from core.types import ProgressCallback
from server.errors import Unprocessable
from server.services import exploration
from server.services.goal_intake import capture
from server.services.reach import reach_stored_goal
from server.services.runs import create_run
from storage import crud
from storage.crud import TrajectoryFilter
from storage.db import session_factory
from storage.store import TrajectoryStore

if TYPE_CHECKING:
    from sqlalchemy.orm import Session, sessionmaker

    from core.kitchen import AlanKitchenEnv
    from core.reproduce import (
        ExplorationRecord,
        GoalResult,
        GoalTrialRecord,
        Manifest,
        ReproduceConfig,
        RunResult,
    )
    from core.reproduce.plan import RunEntry, RunKey
    from server.services.cluster import RayCluster

NAME_PATTERN = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
PARAMETERS = {"preset", "targets", "methods", "seeds", "first_seed", "trajectories", "features", "name", "reach", "ray"}
"""What a "reproduce" job accepts; the output folder is always under the lab's data directory."""


def reproduce_config(params: dict[str, Any]) -> Any:
    """A ``core.reproduce.ReproduceConfig`` from job parameters (preset, targets, methods, seeds,
    trajectories, features); ValueError when one is not valid."""
    from core.reproduce import ReproduceConfig

    unknown = set(params) - PARAMETERS
    if unknown:
        raise ValueError(f"unknown reproduce parameters {sorted(unknown)}; known: {sorted(PARAMETERS)}")
    defaults = ReproduceConfig()
    try:
        return ReproduceConfig(
            preset=str(params.get("preset", defaults.preset)),
            targets=tuple(params.get("targets", defaults.targets)),
            methods=tuple(params.get("methods", defaults.methods)),
            seeds=int(params.get("seeds", defaults.seeds)),
            first_seed=int(params.get("first_seed", defaults.first_seed)),
            trajectories=params.get("trajectories"),
            features=str(params.get("features", defaults.features)),
            reach=bool(params.get("reach", defaults.reach)),
        )
    except (AssertionError, KeyError, TypeError) as error:
        raise ValueError(f"invalid reproduce parameters: {error}") from error


def job_cluster(params: dict[str, Any], ray_address: str | None) -> RayCluster | None:
    """The Ray cluster a job's ``ray`` parameter asks for: the lab's (``ALAN_RAY_ADDRESS``), or None for the lab's
    own worker threads; ValueError when it asks and the lab names none."""
    from server.services.cluster import RayCluster

    if not params.get("ray"):
        return None
    if ray_address is None:
        raise ValueError("this lab names no Ray cluster (set ALAN_RAY_ADDRESS to the address of `ray start --head`)")
    return RayCluster(address=ray_address)


def reproduction_plan(params: dict[str, Any]) -> tuple[Any, str]:
    """(``ReproduceConfig``, folder name) from job parameters; ValueError when either is not valid.
    ``name`` defaults to the preset."""
    config = reproduce_config(params)
    name = str(params.get("name", config.preset))
    if not NAME_PATTERN.match(name):
        raise ValueError(f"reproduction name {name!r} must match {NAME_PATTERN.pattern}")
    return config, name


def run_reproduction(engine: sa.Engine, data_dir: Path, config: ReproduceConfig, out_dir: Path,
                     progress: ProgressCallback | None = None, run_progress: ProgressCallback | None = None,
                     should_stop: Callable[[], bool] | None = None,
                     results: Path | None = None, goal_results: Path | None = None,
                     cluster: RayCluster | None = None, operator: str | None = None) -> dict[str, Any]:
    """Explore every run of ``config`` (a ``core.reproduce.ReproduceConfig``), reach each object's goal with
    each run (unless ``config.reach`` is off), and write the report into ``out_dir``; what the manifest
    marks finished is skipped. ``results`` names a CSV (``docs/results/exploration.csv``) that gets one
    row per explored run, read from the store, as soon as the run finishes (``core.reproduce.merge_results``);
    ``goal_results`` (``docs/results/goals.csv``) likewise gets one row per run as its goal trials finish.

    ``progress`` gets {"kind": "reproduce", "stage", "run", "done", "total"} per finished stage of a run
    (exploration, then reaching: two units per run); ``run_progress`` gets the current run's own events
    (the loop's and reaching's) with its "run" name. Raises ``core.types.Cancelled`` once ``should_stop()``.

    With ``cluster`` each run's exploration is a Ray task on that cluster (``server.services.ray_grid``),
    writing to the same store, whose URL the tasks open; ``run_progress`` then hears nothing of the
    explorations (each run's progress is in the store). Reaching stays in this process: it trains each
    kitchen's goal features once, into the data directory, which parallel tasks would race to write.

    The runs and goals it creates are attributed to ``operator`` (who started the job; None from the command line).
    """
    from core.reproduce import Manifest, write_report

    out_dir = Path(out_dir)
    stages = _Stages(engine, data_dir, config, Manifest.open(out_dir, config), progress, run_progress, should_stop,
                     results, goal_results, operator)
    stages.emit({"kind": "reproduce", "stage": "start", "done": 0, "total": stages.total})
    if cluster is None:
        stages.explore_all()
    else:
        stages.explore_on_ray(cluster)
    if config.reach:
        stages.reach_all()
    exploration_records, trials = _records(engine, config, stages.manifest)
    paths = write_report(out_dir, exploration_records, trials, title=f"ALAN Lab reproduction, preset {config.preset}")
    stages.emit({"kind": "reproduce", "stage": "report", "done": stages.total, "total": stages.total})
    return {"out": str(out_dir), "runs": {name: entry.run_id for name, entry in stages.manifest.runs.items()},
            "goals": dict(stages.manifest.goals), "files": {name: str(path) for name, path in paths.items()},
            "trajectories": len(exploration_records), "trials": len(trials)}


class _Stages:
    """The two stages of a reproduction over its runs, with the manifest saved after each step."""

    def __init__(self, engine: sa.Engine, data_dir: Path, config: ReproduceConfig, manifest: Manifest,
                 progress: ProgressCallback | None, run_progress: ProgressCallback | None,
                 should_stop: Callable[[], bool] | None, results: Path | None = None,
                 goal_results: Path | None = None, operator: str | None = None) -> None:
        self.engine, self.data_dir, self.config, self.manifest = engine, data_dir, config, manifest
        self.operator = operator
        self.results, self.goal_results = results, goal_results
        self.emit = progress or (lambda event: None)
        self.inner = run_progress or (lambda event: None)
        self.should_stop = should_stop
        self.sessions = session_factory(engine)
        self.keys = config.keys()
        self.total, self.done = (2 if config.reach else 1) * len(self.keys), 0

    def finished(self, stage: str, key: RunKey, skipped: bool) -> None:
        self.done += 1
        self.emit({"kind": "reproduce", "stage": stage, "run": key.name, "skipped": skipped, "done": self.done,
                   "total": self.total})

    def _reporter(self, name: str) -> ProgressCallback:
        """The current run's own events, passed on with its name."""
        return lambda event: self.inner({**event, "run": name})

    def known(self, entry: RunEntry | None) -> TypeGuard[RunEntry]:
        with self.sessions() as session:
            return entry is not None and crud.get_run(session, entry.run_id) is not None

    def explore_all(self) -> None:
        """Explore each run to its total: a new run for a key the store does not know, a resume for one
        left stopped; one kitchen per shape, shared by the runs that fit it."""
        store = TrajectoryStore(self.engine)
        envs: dict[tuple, AlanKitchenEnv] = {}
        try:
            for key in self.keys:
                entry = self._entry_to_explore(key)
                if entry is None:
                    continue
                clock = _WallClock(entry, self.manifest.save)
                try:
                    self._explore(store, key, entry.run_id, envs, clock.tick)
                finally:
                    clock.tick(force=True)
                self._explored(key, entry)
        finally:
            for env in envs.values():
                env.close()

    def explore_on_ray(self, cluster: RayCluster) -> None:
        """Explore each run as a Ray task (``server.services.ray_grid``): the runs are created here, in the
        store the tasks write to, and each is marked explored (and its results row merged) as its task
        finishes; a wall time counts the attempt that finished. Cells that failed are named in the
        ``CellsFailed`` raised once the others are done; the next invocation retries them."""
        from server.services.cluster import connected
        from server.services.ray_grid import Cell, CellsFailed, run_cells

        cells, keys = [], {}
        for key in self.keys:
            entry = self._entry_to_explore(key)
            if entry is not None:
                cells.append(Cell(key.name, entry.run_id))
                keys[key.name] = key

        def finished(cell: Cell, result: dict[str, Any]) -> None:
            entry = self.manifest.runs[cell.name]
            entry.wall_s += result["wall_s"]
            self._explored(keys[cell.name], entry)

        url = self.engine.url.render_as_string(hide_password=False)
        with connected(cluster):
            failures = run_cells(cluster, url, self.data_dir, cells, finished, self.should_stop)
        if failures:
            raise CellsFailed("cells failed on Ray: " + "; ".join(f"{cell.name}: {error}" for cell, error in failures))

    def _entry_to_explore(self, key: RunKey) -> RunEntry | None:
        """The manifest's entry of a run still to explore (created in the store when new), or None (reported
        as skipped) when it has been explored."""
        entry = self.manifest.runs.get(key.name)
        if self.known(entry) and entry.explored:
            self.finished("explore", key, skipped=True)
            return None
        if not self.known(entry):
            entry = self.manifest.runs[key.name] = self._new_run(key)
            self.manifest.save()
        return entry

    def _explored(self, key: RunKey, entry: RunEntry) -> None:
        entry.explored = True
        self.manifest.save()
        if self.results is not None:
            from core.reproduce import merge_results

            merge_results(self.results, [_result(self.sessions, entry)])
        self.finished("explore", key, skipped=False)

    def _new_run(self, key: RunKey) -> RunEntry:
        from core.explore import explore_config
        from core.reproduce.plan import RunEntry

        run_config = explore_config(self.config.preset, key.kitchen, key.target, key.method, seed=key.seed,
                                    trajectories=self.config.trajectories, device=self.config.device)
        with self.sessions() as session:
            return RunEntry(run_id=create_run(session, run_config.to_dict(), f"reproduce {key.name}",
                                              self.operator).id)

    def _explore(self, store: TrajectoryStore, key: RunKey, run_id: int, envs: dict[tuple, AlanKitchenEnv],
                 tick: Callable[[], None] = lambda: None) -> None:
        """Explore one run to its total; ``tick`` is called on every progress event (the wall clock)."""
        from core.kitchen import AlanKitchenEnv

        config = exploration.stored_config(self.sessions, run_id)
        shape = (config.kitchen, config.target, config.env.image_size, config.env.episode_length,
                 config.env.reset_mode, config.env.controller)
        if shape not in envs:
            envs[shape] = AlanKitchenEnv(kitchen=config.kitchen, target=config.target,
                                         image_size=config.env.image_size, episode_length=config.env.episode_length,
                                         reset_mode=config.env.reset_mode, controller=config.env.controller)

        def progress(event: dict[str, Any]) -> None:
            tick()
            self.inner({**event, "run": key.name, "run_id": run_id})

        exploration.explore_run(self.sessions, store, self.data_dir, run_id, config, progress=progress,
                                should_stop=self.should_stop, env=envs[shape])

    def reach_all(self) -> None:
        """Reach each object's goal (captured once per object, into the manifest) with each run, 10 trials."""
        from core.goals import ReachConfig

        for key in self.keys:
            entry = self.manifest.runs[key.name]
            if entry.reached:
                self.finished("reach", key, skipped=True)
                continue
            if key.target not in self.manifest.goals:
                with self.sessions() as session:
                    run = crud.get_run(session, entry.run_id)
                    assert run is not None, f"the manifest's run {entry.run_id} is in the store"
                    size = run.config["env"]["image_size"]
                self.manifest.goals[key.target] = _goal_for(self.sessions, key.target, size, self.operator)
                self.manifest.save()
            reach = ReachConfig(features=self.config.features, seed=key.seed)
            reach_stored_goal(self.engine, self.data_dir, self.manifest.goals[key.target], entry.run_id, reach,
                              progress=self._reporter(key.name), should_stop=self.should_stop,
                              device=self.config.device, replace=True, operator=self.operator)
            entry.reached = True
            self.manifest.save()
            if self.goal_results is not None:
                from core.reproduce import merge_goal_results

                merge_goal_results(self.goal_results, [_goal_result(self.sessions, entry, self.manifest.goals[key.target])])
            self.finished("reach", key, skipped=False)


class _WallClock:
    """A run's exploration wall time, added to its manifest entry as it goes and saved at most every
    ``every`` seconds, so a session that is killed (no ``finally`` runs) loses at most that much of it.
    Progress comes from the sampler's and the trainer's threads, so ticks (and the manifest's writes) are
    serialised."""

    def __init__(self, entry: RunEntry, save: Callable[[], None], every: float = 30.0) -> None:
        self.entry, self.save, self.every = entry, save, every
        self.mark = self.saved = time.perf_counter()
        self.lock = threading.Lock()

    def tick(self, force: bool = False) -> None:
        with self.lock:
            now = time.perf_counter()
            self.entry.wall_s += now - self.mark
            self.mark = now
            if force or now - self.saved >= self.every:
                self.save()
                self.saved = now


GOAL_SEEDS = range(3)
"""The reset seeds tried, in order, when a reproduction captures an object's goal: the first whose expert reaches it."""


def _goal_for(sessions: sessionmaker[Session], target: str, image_size: int, operator: str | None = None) -> int:
    """Capture ``target``'s goal with the scripted expert (the first of ``GOAL_SEEDS`` that reaches it) and store it."""
    from core.reproduce import kitchen_of

    failures = []
    for seed in GOAL_SEEDS:
        try:
            with sessions() as session:
                return capture(session, kitchen_of(target), target, image_size, seed,
                               name=f"{target} (reproduce)", operator=operator).id
        except Unprocessable as error:
            failures.append(error.detail)
    raise RuntimeError(f"no goal for {target}: {'; '.join(failures)}")


def _result(sessions: sessionmaker[Session], entry: RunEntry) -> RunResult:
    """One results row of a finished run, from the store: its explored trajectories and their oracle successes."""
    from core.reproduce import RunResult

    with sessions() as session:
        run = crud.get_run(session, entry.run_id)
        assert run is not None, entry.run_id
        explored = crud.count_trajectories(session, TrajectoryFilter(run_id=entry.run_id, phase="explore"))
        successes = crud.count_trajectories(session, TrajectoryFilter(run_id=entry.run_id, phase="explore",
                                                                      success=True))
        return RunResult(run.kitchen, run.target, run.method, run.seed, run.preset, explored, successes, entry.wall_s)


def _goal_result(sessions: sessionmaker[Session], entry: RunEntry, goal_id: int) -> GoalResult:
    """One goals.csv row of a run's trials on its object's goal, from the store (the operator's verdict
    where given, else the oracle's)."""
    from core.reproduce import GoalResult

    with sessions() as session:
        run = crud.get_run(session, entry.run_id)
        assert run is not None, entry.run_id
        trials = crud.list_goal_trials(session, goal_id=goal_id, run_id=entry.run_id)
        verdicts = [trial.human_success if trial.human_success is not None else trial.oracle_success for trial in trials]
        return GoalResult(run.kitchen, run.target, run.method, run.seed, run.preset, len(trials),
                          sum(1 for verdict in verdicts if verdict))


def _records(engine: sa.Engine, config: ReproduceConfig, manifest: Manifest
             ) -> tuple[list[ExplorationRecord], list[GoalTrialRecord]]:
    """The report's records of every run in the manifest, read back from the store (a trajectory's
    ``human_success``: the majority of its current labels, as ``/api/labels/agreement`` counts it)."""
    from core.reproduce import ExplorationRecord, GoalTrialRecord

    exploration_records, trials = [], []
    with session_factory(engine, read_only=True)() as session:
        for key in config.keys():
            entry = manifest.runs.get(key.name)
            if entry is None or not entry.explored:
                continue
            count = crud.count_trajectories(session, TrajectoryFilter(run_id=entry.run_id))
            human = crud.human_verdicts(session, entry.run_id)
            for row in crud.list_trajectory_summaries(session, TrajectoryFilter(run_id=entry.run_id), limit=count):
                exploration_records.append(ExplorationRecord(key.target, key.method, key.seed, entry.run_id,
                                                             row._mapping["index"], row.phase, bool(row.success),
                                                             human.get(row.id)))
            goal_id = manifest.goals.get(key.target)
            if goal_id is None or not entry.reached:
                continue
            for trial in crud.list_goal_trials(session, goal_id=goal_id, run_id=entry.run_id):
                trials.append(GoalTrialRecord(key.target, key.method, key.seed, entry.run_id, goal_id, trial.trial,
                                              trial.oracle_success, trial.human_success, trial.distance))
    return exploration_records, trials
