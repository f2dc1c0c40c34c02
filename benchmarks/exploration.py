"""Exploration speed: the wall time of one explored trajectory while the trainer thread updates the networks."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


def scratch_data_dir(path: Path, lab_data_dir: Path) -> Path:
    """``path`` made a data directory of its own, holding the lab's segmenter (the one under ``lab_data_dir``)."""
    from benchmarks.change import bench_segmenter
    from core.change.checkpoints import model_path
    from core.change.segmenter import save_segmenter

    segmenter, weights = bench_segmenter(lab_data_dir)
    path.mkdir(parents=True, exist_ok=True)
    save_segmenter(segmenter, model_path(path), {"command": "alan bench", "weights": weights})
    return path


@dataclass(frozen=True)
class TrajectoryBench:
    """An exploration run shortened to reach explored trajectories quickly, at ``preset``'s sizes.

    The random phase and the pre-training only fill the store and warm the model up; the figure is the
    median over explored trajectories after the first (during the first the trainer has nothing owed:
    the sampler waited for the pre-training), so each measured one runs beside
    ``updates_per_trajectory`` world-model, ensemble and policy updates in the trainer thread.
    """

    preset: str = "small"
    method: str = "alan"
    random_trajectories: int = 3
    pretrain_updates: int = 10
    explore_trajectories: int = 4

    def __post_init__(self) -> None:
        assert self.explore_trajectories >= 2, "the first explored trajectory runs without concurrent training"


def measure_trajectory(bench: TrajectoryBench, work_dir: Path, lab_data_dir: Path) -> dict[str, float | str]:
    """Run the loop (``core.explore.run_exploration``, asynchronous trainer) into a fresh store under
    ``work_dir`` (with the segmenter of the lab's ``lab_data_dir``) and report the loop's own ``time/*``
    metrics of the measured trajectories."""
    from core.explore import resolve, run_exploration
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    config = resolve(bench.preset, method=bench.method, schedule={
        "random_trajectories": bench.random_trajectories,
        "explore_trajectories": bench.explore_trajectories,
        "pretrain_updates": bench.pretrain_updates,
        "synchronous": False,
    })
    recorded: dict[int, dict[str, float]] = {}

    def metrics(step: int, values: dict[str, float]) -> None:
        if "time/trajectory_s" in values:
            recorded[step - 1] = values

    data_dir = scratch_data_dir(work_dir, lab_data_dir)
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        run_id = crud.create_run(session, kitchen=config.kitchen, target=config.target, method=config.method,
                                 preset=config.preset, config=config.to_dict(), name="alan bench").id
    try:
        summary = run_exploration(config, TrajectoryStore(engine), run_id, data_dir=data_dir, metrics=metrics)
    finally:
        engine.dispose()
    first_measured = bench.random_trajectories + 1
    measured = [recorded[index] for index in range(first_measured, config.schedule.total_trajectories)]
    assert measured, sorted(recorded)

    def median(name: str) -> float:
        return float(np.median([values[name] for values in measured if name in values]))

    figures: dict[str, float | str] = {
        "trajectory_s": median("time/trajectory_s"),
        "trajectory_env_ms_per_step": median("time/env_ms_per_step"),
        "trajectory_label_s": median("time/label_s"),
        "trajectory_steps": float(config.env.episode_length),
        "trajectory_updates_per_trajectory": float(config.schedule.updates_per_trajectory),
        "trajectory_total_updates": float(summary["updates"]),
        "trajectory_preset": f"{bench.preset}/{bench.method}",
    }
    if any("time/plan_ms_per_action" in values for values in measured):
        figures["trajectory_plan_ms_per_action"] = median("time/plan_ms_per_action")
    return figures


@dataclass(frozen=True)
class PaperRunBench:
    """A ``preset`` run cut to a few trajectories, timed by the loop's own metrics and extrapolated to
    the full schedule of ``extrapolate_to`` (``paper_run_s``).

    How the extrapolation goes (the loop's three phases, ``core.explore.loop``): the random phase's
    trajectories run alone; then the sampler waits for ``pretrain_updates``; then the explored
    trajectories and the trainer's ``updates_per_trajectory`` updates per stored trajectory. The run is
    timed under the preset's own schedule. Synchronous (the presets' default) the two take turns: the
    sampler waits for the updates each stored trajectory owes, and the trainer for the next trajectory:

        R·t_random + P·t_update + E·t_explore + E·k·t_update

    Asynchronous (``schedule.synchronous=false``) they run side by side, so that phase lasts as long as
    the slower of the two: ``max(E·t_explore, E·k·t_update)`` in place of the sum. t_update is one
    update's wall time (world model, ensemble, and the AWR step every ``awr_every`` updates, amortised),
    t_explore one explored trajectory's, each measured as the schedule runs them (beside the other thread
    when asynchronous). The estimate leaves out checkpoints and the trainer's drain at the end (seconds).
    """

    preset: str = "paper"
    method: str = "alan"
    random_trajectories: int = 2
    pretrain_updates: int = 5
    explore_trajectories: int = 3
    extrapolate_to: str = "paper"

    def __post_init__(self) -> None:
        assert self.explore_trajectories >= 2, "the first explored trajectory runs without concurrent training"


def measure_paper_run(bench: PaperRunBench, work_dir: Path, lab_data_dir: Path) -> dict[str, float | str]:
    """``paper_run_s`` (see ``PaperRunBench``), the loop's own CEM per action and its parts."""
    from core.explore import resolve, run_exploration
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    config = resolve(bench.preset, method=bench.method, schedule={
        "random_trajectories": bench.random_trajectories,
        "explore_trajectories": bench.explore_trajectories,
        "pretrain_updates": bench.pretrain_updates,
    })
    trajectories: dict[int, dict[str, float]] = {}
    updates: list[dict[str, float]] = []

    def metrics(step: int, values: dict[str, float]) -> None:
        if "time/trajectory_s" in values:
            trajectories[step - 1] = values
        if "time/update_s" in values:
            updates.append(values)

    data_dir = scratch_data_dir(work_dir, lab_data_dir)
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        run_id = crud.create_run(session, kitchen=config.kitchen, target=config.target, method=config.method,
                                 preset=config.preset, config=config.to_dict(), name="alan bench (paper run)").id
    try:
        run_exploration(config, TrajectoryStore(engine), run_id, data_dir=data_dir, metrics=metrics)
    finally:
        engine.dispose()
    random_phase = [trajectories[index]["time/trajectory_s"] for index in range(bench.random_trajectories)
                    if index in trajectories]
    explored = [trajectories[index] for index in range(bench.random_trajectories + 1, config.schedule.total_trajectories)
                if index in trajectories]
    assert random_phase and explored and updates, (sorted(trajectories), len(updates))
    # The trainer's records average its updates over each publish window; weigh them equally.
    awr_every = config.schedule.awr_every
    update_s = float(np.median([values["time/update_s"] + values.get("time/sample_batch_s", 0.0) for values in updates]))
    awr_s = float(np.median([values["time/awr_update_s"] for values in updates if "time/awr_update_s" in values]
                            or [0.0]))
    t_update = update_s + awr_s / awr_every
    t_random = float(np.median(random_phase))
    t_explore = float(np.median([values["time/trajectory_s"] for values in explored]))

    target = resolve(bench.extrapolate_to).schedule
    sampler_s = target.explore_trajectories * t_explore
    trainer_s = target.explore_trajectories * target.updates_per_trajectory * t_update
    assert config.schedule.synchronous == target.synchronous, "time the schedule that is extrapolated to"
    explore_phase_s = sampler_s + trainer_s if target.synchronous else max(sampler_s, trainer_s)
    figures: dict[str, float | str] = {
        "paper_run_s": target.random_trajectories * t_random + target.pretrain_updates * t_update + explore_phase_s,
        "paper_run_bound": "trainer" if trainer_s > sampler_s else "sampler",
        "paper_run_schedule": "synchronous" if target.synchronous else "asynchronous",
        "paper_run_update_s": t_update,
        "paper_run_random_trajectory_s": t_random,
        "paper_run_explore_trajectory_s": t_explore,
        "paper_run_measured": f"{bench.preset}/{bench.method}: {bench.random_trajectories} random + "
                              f"{bench.explore_trajectories} explored, {len(updates)} trainer records",
    }
    plans = [values["time/plan_ms_per_action"] for values in explored if "time/plan_ms_per_action" in values]
    if plans:
        figures["loop_cem_ms_per_action"] = float(np.median(plans))
        figures["loop_cem_cpu_ms_per_action"] = float(np.median(
            [values["time/plan_cpu_ms_per_action"] for values in explored if "time/plan_cpu_ms_per_action" in values]))
    return figures
