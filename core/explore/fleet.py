"""A sampling fleet: N robots, each its own kitchen, f_c and acting networks with its own seed, feeding one trainer
through the store; the trainer's weights go out to them with a version number.

Beyond the paper (one robot). The trainer is Algorithm 1's second loop as in ``core.explore.loop``; the
first loop is split across the robots, which the coordinator (``run_fleet``) hands one trajectory index
at a time. How robots run (Ray actors on a cluster) is the ``RobotPool``'s business, outside core.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from core.explore.agent import ExplorationAgent
from core.explore.checkpoint import load_checkpoint, run_dir, save_checkpoint, save_config
from core.explore.loop import (
    ExplorationStore,
    MetricSink,
    make_labeller,
    open_env,
    trajectory_actor,
    trajectory_metrics_of,
)
from core.explore.presets import ExploreConfig
from core.explore.rollout import collect_trajectory
from core.explore.trainer import Schedule, Trainer, rng_state
from core.runtime import configure_threads, select_device
from core.types import Cancelled, Phase, ProgressCallback, Trajectory

Weights = dict[str, dict[str, torch.Tensor]]


def robot_seed(seed: int, robot: int) -> int:
    """Robot ``robot``'s own seed in a run seeded ``seed``: its kitchen starts fresh from it."""
    return int(np.random.SeedSequence([seed, robot, 13]).generate_state(1)[0])


class Robot:
    """One sampling kitchen of a fleet: the kitchen, f_c and an acting copy of the networks, loaded with the
    weights version it is handed. Its first trajectory starts a fresh kitchen from ``robot_seed``; the later
    ones continue from where the previous left the objects (the paper's continual play). Each trajectory's
    draws are seeded by its index in the run, so no two robots draw alike. ``threads``: torch's intra-op threads
    in this process (``core.runtime.configure_threads``'s default otherwise)."""

    def __init__(self, config: ExploreConfig, data_dir: Path, robot: int, threads: int | None = None) -> None:
        configure_threads(threads)
        self.config, self.robot, self.seed = config, robot, robot_seed(config.seed, robot)
        self.device = select_device(config.device)
        self.env, _ = open_env(config, None)
        self.labeller = make_labeller(config, data_dir, self.device, lambda event: None)
        self.acting = ExplorationAgent(config, self.device)
        self.version: int | None = None
        self.collected = 0
        self.interventions_total = 0

    def load(self, weights: Weights, version: int) -> None:
        self.acting.load_weights(weights)
        self.version = version

    def collect(self, index: int) -> tuple[Trajectory, dict[str, float]]:
        """Trajectory ``index`` of the run, acted with the loaded weights; with its robot and weights version
        in ``info``, and its metrics."""
        assert self.version is not None, "a robot acts with weights it was given"
        config = self.config
        phase: Phase = "random" if index < config.schedule.random_trajectories else "explore"
        actor = trajectory_actor(config, self.acting, phase, index, self.env.action_space.shape[0], lambda: None)
        started = time.perf_counter()
        trajectory, timings = collect_trajectory(self.env, actor, self.labeller, phase,
                                                 self.seed if self.collected == 0 else None, self.interventions_total)
        self.collected += 1
        self.interventions_total = trajectory.info["interventions_total"]
        trajectory.info.update(method=config.method, weights_version=self.version, robot=self.robot,
                               robot_seed=self.seed)
        return trajectory, trajectory_metrics_of(trajectory, timings, actor, time.perf_counter() - started)

    def close(self) -> None:
        self.env.close()


class RobotPool(Protocol):
    """The robots of a fleet as the coordinator drives them: each stores the trajectories it collects."""

    size: int

    def share(self, weights: Weights) -> Any:
        """A handle on ``weights`` that every robot can load (put once, read by all)."""
        ...

    def submit(self, robot: int, index: int, weights: Any, version: int) -> None:
        """Have ``robot`` collect and store trajectory ``index`` with the shared ``weights`` of ``version``."""
        ...

    def finished(self, timeout: float) -> list[tuple[int, dict[str, Any]]]:
        """(robot, result) of the submissions done within ``timeout`` seconds; a result holds the trajectory's
        "index", "phase", "success", "weights_version" and "metrics"."""
        ...

    def cancel(self) -> None:
        """Abandon what is in flight (an unfinished trajectory is never stored)."""
        ...


class _Published:
    """The trainer's latest weights and their version, and the handle the robots were last given on them."""

    def __init__(self, weights: Weights, lock: threading.Lock) -> None:
        self.lock = lock
        self.weights, self.version = weights, 0
        self.shared: tuple[int, Any] | None = None

    def publish(self, weights: Weights) -> None:  # the trainer's callback, called with the lock held
        self.weights, self.version = weights, self.version + 1

    def handle(self, pool: RobotPool) -> tuple[Any, int]:
        """The newest weights as a pool handle, shared once per version."""
        with self.lock:
            weights, version = self.weights, self.version
        if self.shared is None or self.shared[0] != version:
            self.shared = (version, pool.share(weights))
        return self.shared[1], version


def run_fleet(config: ExploreConfig, store: ExplorationStore, run_id: int, pool: RobotPool, *, data_dir: Path,
              progress: ProgressCallback | None = None, should_stop: Callable[[], bool] | None = None,
              metrics: MetricSink | None = None) -> dict[str, Any]:
    """Explore run ``run_id`` (empty) to ``config``'s total with ``pool``'s robots feeding one trainer (a thread
    here) through ``store``.

    Indices go out in order to whichever robot is free: random-phase ones at once, explored ones once the
    trainer has its pretraining updates (and, with ``schedule.synchronous``, has caught up with the update
    ratio). Each robot acts with the newest weights version when it is handed an index. The learner is
    checkpointed every ``checkpoint_every`` trajectories and at the end (for reaching; a fleet run is not
    resumed). Returns a summary with the trajectories per robot, the rate, and the update ratio the
    trainer kept while the robots sampled.
    """
    emit = progress or (lambda event: None)
    write_metrics = metrics or (lambda step, values: None)
    schedule_config = config.schedule
    total = schedule_config.total_trajectories
    directory = run_dir(data_dir, run_id)
    if store.count(run_id) or load_checkpoint(directory) is not None:
        raise ValueError(f"run {run_id} already has trajectories or a checkpoint; a fleet explores a new run")
    configure_threads()
    save_config(directory, config)
    torch.manual_seed(config.seed)
    learner = ExplorationAgent(config, select_device(config.device))
    trainer_rng = np.random.default_rng([config.seed, 1])
    schedule, lock = Schedule(schedule_config, stored=0, updates=0), threading.Lock()
    published = _Published(learner.weights(), lock)

    def record(step: int, values: dict[str, float]) -> None:
        write_metrics(step, values)
        emit({"kind": "train", "updates": step, "metrics": values})

    def check_stop() -> None:
        if should_stop is not None and should_stop():
            raise Cancelled(f"run {run_id} stopped")

    def checkpoint() -> None:
        with lock:
            payload = {"agent": learner.training_state(), "trainer_rng": trainer_rng.bit_generator.state,
                       "rng": rng_state(), "updates": schedule.updates, "stored": schedule.stored,
                       "config": config.to_dict()}
        path = save_checkpoint(directory, payload)
        emit({"kind": "checkpoint", "step": payload["stored"], "path": str(path.relative_to(data_dir)),
              "metrics": {"updates": payload["updates"]}})

    def ready(index: int) -> bool:
        if index < schedule_config.random_trajectories:
            return True
        target = schedule.allowance() if schedule_config.synchronous else schedule_config.pretrain_updates
        return schedule.stored >= schedule_config.random_trajectories and schedule.updates >= target

    trainer = Trainer(learner, store, run_id, schedule, trainer_rng, lock, published.publish, record)
    trainer.start()
    emit({"kind": "start", "done": 0, "total": total, "resumed": False, "robots": pool.size})
    free, in_flight = list(range(pool.size)), {}
    next_index, successes, per_robot, versions = 0, 0, Counter[int](), Counter[int]()
    started, stored_at = time.perf_counter(), []
    try:
        while schedule.stored < total:
            check_stop()
            schedule.raise_if_failed()
            while free and next_index < total and ready(next_index):
                robot = free.pop(0)
                handle, version = published.handle(pool)
                pool.submit(robot, next_index, handle, version)
                in_flight[robot], next_index = next_index, next_index + 1
            if not in_flight:  # every robot waits on the trainer
                with schedule.condition:
                    schedule.condition.wait(timeout=0.2)
                continue
            for robot, result in pool.finished(timeout=0.2):
                free.append(robot)
                assert in_flight.pop(robot) == result["index"], (robot, result["index"])
                schedule.trajectory_stored()
                stored_at.append(time.perf_counter())
                successes += int(result["success"])
                per_robot[robot] += 1
                versions[result["weights_version"]] += 1
                values = {**result["metrics"], "explore/successes": float(successes), "fleet/robot": float(robot),
                          "fleet/weights_version": float(result["weights_version"])}
                write_metrics(schedule.stored, values)
                emit({"kind": "trajectory", "done": schedule.stored, "total": total, "index": result["index"],
                      "phase": result["phase"], "success": result["success"], "robot": robot, "metrics": values})
                if schedule.stored % schedule_config.checkpoint_every == 0:
                    checkpoint()
        sampling_s, updates_while_sampling = time.perf_counter() - started, schedule.updates
        # The training the last trajectories are owed, so the saved model has seen all the data.
        schedule.wait_for_updates(schedule.allowance(), check_stop)
    except Cancelled:
        pool.cancel()
        trainer.stop()
        checkpoint()
        emit({"kind": "cancelled", "done": schedule.stored, "total": total})
        raise
    finally:
        trainer.stop()
    checkpoint()
    explored = total - schedule_config.random_trajectories
    summary = {
        "run_id": run_id, "method": config.method, "total": total, "stored": store.count(run_id),
        "updates": schedule.updates, "successes": successes, "robots": {str(r): per_robot[r] for r in range(pool.size)},
        "weights_versions": len(versions), "sampling_s": sampling_s,
        "trajectories_per_minute": 60.0 * total / sampling_s,
        # The rate once every robot has delivered its first trajectory (its kitchen and networks built).
        "warm_trajectories_per_minute": _warm_rate(stored_at, pool.size),
        # Updates made per explored trajectory while the robots sampled, against the configured ratio.
        "updates_while_sampling": updates_while_sampling,
        "update_ratio": (updates_while_sampling - schedule_config.pretrain_updates) / explored if explored else None,
        "configured_update_ratio": schedule_config.updates_per_trajectory,
        "checkpoint": str(directory / "checkpoint.pt"),
    }
    emit({"kind": "finished", "done": summary["stored"], "total": total, "summary": summary})
    return summary


def _warm_rate(stored_at: list[float], robots: int) -> float | None:
    """Trajectories per minute after the first ``robots`` were stored (None when no more came)."""
    if len(stored_at) <= robots or stored_at[-1] == stored_at[robots - 1]:
        return None
    return 60.0 * (len(stored_at) - robots) / (stored_at[-1] - stored_at[robots - 1])
