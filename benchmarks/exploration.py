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
