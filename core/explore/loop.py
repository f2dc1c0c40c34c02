"""Algorithm 1: the sampler (this thread) and the trainer (a second thread) of one exploration run."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from core.explore.actors import method_actor
from core.explore.agent import ExplorationAgent
from core.explore.checkpoint import load_checkpoint, run_dir, save_checkpoint, save_config
from core.explore.presets import ExploreConfig
from core.explore.rollout import Labeller, RandomActor, RolloutTimings, collect_trajectory
from core.explore.trainer import Schedule, Trainer, restore_rng_state, rng_state
from core.runtime import configure_threads, select_device
from core.types import Cancelled, Phase, ProgressCallback, ReplaySink, ReplaySource, Trajectory


class ExplorationStore(ReplaySink, ReplaySource, Protocol):
    """What the loop needs from the store: trajectories in (the sampler) and out (the trainer)."""


MetricSink = Callable[[int, dict[str, float]], None]
"""Records named metrics of the run at a step: ``loss/...`` at the update count, ``explore/...``,
``plan/...`` and ``time/...`` of a trajectory at the number of trajectories stored."""


def trajectory_seed(seed: int, index: int) -> int:
    """The seed of trajectory ``index``'s draws: fixed by the run seed, so resume and reruns agree.
    The kitchen is reset with it at the first trajectory of a session (a fresh kitchen)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def run_exploration(
    config: ExploreConfig,
    store: ExplorationStore,
    run_id: int,
    *,
    data_dir: Path,
    progress: ProgressCallback | None = None,
    should_stop: Callable[[], bool] | None = None,
    metrics: MetricSink | None = None,
    env: Any | None = None,
) -> dict[str, Any]:
    """Explore until the run holds ``config.schedule.total_trajectories`` trajectories; resumable.

    Resumes from ``<data_dir>/runs/<run_id>/checkpoint.pt`` when it exists; trajectories stored after
    that checkpoint are kept and counted (the store's count is the next index). Raises
    ``core.types.Cancelled`` at a safe point (between steps; a partial trajectory is dropped) once
    ``should_stop()`` is true, after saving a checkpoint. ``metrics`` receives every metric as the
    run goes (the CLI and the server write them to the store's Metric table). ``env``, an
    ``AlanKitchenEnv`` built for the config's kitchen, target and sizes, is reused instead of building
    one (it is reset fresh, and left open); building the kitchen and its renderer costs seconds.
    Returns a summary.
    """
    run = _set_up(config, store, run_id, data_dir, env, progress or (lambda event: None),
                  metrics or (lambda step, values: None), should_stop)
    schedule, emit = run.schedule, run.emit
    trainer = Trainer(run.learner, store, run_id, schedule, run.trainer_rng, run.lock, run.weights.publish,
                      run.record)
    sampler = Sampler(run)  # before the trainer publishes: its acting copy is on the weights the run starts with
    trainer.start()
    emit({"kind": "start", "done": sampler.start, "total": run.total, "resumed": run.resumed})
    try:
        # The sampler (Algorithm 1, first loop); the trainer thread runs the second.
        for index in range(sampler.start, run.total):
            sampler.step(index)
            if (index + 1) % config.schedule.checkpoint_every == 0:
                run.checkpoint()
        # Finish the training the last trajectories are owed, so the saved model has seen all the data
        schedule.wait_for_updates(schedule.allowance(), run.check_stop)
    except Cancelled:
        trainer.stop()
        run.checkpoint()
        emit({"kind": "cancelled", "done": schedule.stored, "total": run.total})
        raise
    finally:
        trainer.stop()
        if run.owns_env:
            run.env.close()
    run.checkpoint()
    summary = _summary(run, sampler)
    emit({"kind": "finished", "done": summary["stored"], "total": run.total, "summary": summary})
    return summary


class _Weights:
    """The trainer's latest published weights and their version, handed to the sampler's acting copy."""

    def __init__(self, version: int = 0) -> None:
        self.version = version  # publications so far, a resumed run's counted on from its checkpoint's
        self.weights: dict[str, dict[str, torch.Tensor]] | None = None

    def publish(self, weights: dict[str, dict[str, torch.Tensor]]) -> None:
        self.weights = weights
        self.version += 1


@dataclass
class _Run:
    """One run as the sampler loop sees it, built by ``_set_up``: the kitchen and f_c, the two copies
    of the networks (the learner trains, the acting copy plans), the shared schedule and the sinks."""

    config: ExploreConfig
    store: ExplorationStore
    run_id: int
    data_dir: Path
    directory: Path
    emit: Callable[[dict[str, Any]], None]
    write_metrics: MetricSink
    should_stop: Callable[[], bool] | None
    env: Any
    owns_env: bool
    labeller: Labeller
    learner: ExplorationAgent
    acting: ExplorationAgent
    trainer_rng: np.random.Generator
    schedule: Schedule
    resumed: bool
    lock: threading.Lock = field(default_factory=threading.Lock)
    weights: _Weights = field(default_factory=_Weights)

    @property
    def total(self) -> int:
        return self.config.schedule.total_trajectories

    def check_stop(self) -> None:
        if self.should_stop is not None and self.should_stop():
            raise Cancelled(f"run {self.run_id} stopped")

    def record(self, step: int, values: dict[str, float]) -> None:
        """The trainer's averaged metrics at an update count."""
        self.write_metrics(step, values)
        self.emit({"kind": "train", "updates": step, "metrics": values})

    def checkpoint(self) -> None:
        """Save the learner, the RNG states and the counters, consistently (the trainer holds the lock)."""
        with self.lock:
            payload = {
                "agent": self.learner.training_state(),
                "trainer_rng": self.trainer_rng.bit_generator.state,
                "rng": rng_state(),
                "updates": self.schedule.updates,
                "weights_version": self.weights.version,
                "stored": self.schedule.stored,
                "config": self.config.to_dict(),
            }
        path = save_checkpoint(self.directory, payload)
        self.emit({"kind": "checkpoint", "step": payload["stored"], "path": str(path.relative_to(self.data_dir)),
                   "metrics": {"updates": payload["updates"]}})


def open_env(config: ExploreConfig, env: Any | None) -> tuple[Any, bool]:
    """The given kitchen, checked against the config, or a new one -> (env, whether this run owns it)."""
    from core.kitchen import AlanKitchenEnv

    owns_env = env is None
    if env is None:
        env = AlanKitchenEnv(
            kitchen=config.kitchen,
            target=config.target,
            image_size=config.env.image_size,
            episode_length=config.env.episode_length,
            reset_mode=config.env.reset_mode,
            controller=config.env.controller,
        )
    given = (env.kitchen, env.target, env.image_size, env.episode_length, env.reset_mode, env.controller_config)
    wanted = (config.kitchen, config.target, config.env.image_size, config.env.episode_length, config.env.reset_mode,
              config.env.controller)
    assert given == wanted, f"the environment {given} does not match the config {wanted}"
    return env, owns_env


def make_labeller(config: ExploreConfig, data_dir: Path, device: torch.device,
                  emit: Callable[[dict[str, Any]], None]) -> Labeller:
    """f_c with the lab's robot segmenter m_phi (trained first if the data directory has none)."""
    from core.change import change_images
    from core.change.checkpoints import load_or_train_segmenter

    emit({"kind": "status", "message": "loading the robot segmenter"})
    segmenter = load_or_train_segmenter(data_dir, progress=emit, device=device)

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, config.change, reference="first")

    return labeller


def _set_up(config: ExploreConfig, store: ExplorationStore, run_id: int, data_dir: Path, env: Any | None,
            emit: Callable[[dict[str, Any]], None], write_metrics: MetricSink,
            should_stop: Callable[[], bool] | None) -> _Run:
    """Set up the kitchen, f_c and the networks, and resume them from the run's checkpoint if it has one."""
    configure_threads()
    device = select_device(config.device)
    directory = run_dir(data_dir, run_id)
    save_config(directory, config)
    env, owns_env = open_env(config, env)
    labeller = make_labeller(config, data_dir, device, emit)
    torch.manual_seed(config.seed)
    learner = ExplorationAgent(config, device)
    acting = ExplorationAgent(config, device)
    trainer_rng = np.random.default_rng([config.seed, 1])
    checkpoint = load_checkpoint(directory)
    updates = version = 0
    if checkpoint is not None:
        learner.load_training_state(checkpoint["agent"])
        trainer_rng.bit_generator.state = checkpoint["trainer_rng"]
        restore_rng_state(checkpoint["rng"])
        updates = checkpoint["updates"]
        # Checkpoints before the version was saved: the trainer publishes every ``publish_every`` updates (and
        # at the end of each synchronous allowance, which those schedules' multiples of it make the same).
        version = int(checkpoint.get("weights_version", updates // config.schedule.publish_every))
    acting.load_weights(learner.weights())
    schedule = Schedule(config.schedule, stored=store.count(run_id), updates=updates)
    return _Run(config, store, run_id, data_dir, directory, emit, write_metrics, should_stop, env, owns_env, labeller,
                learner, acting, trainer_rng, schedule, resumed=checkpoint is not None, weights=_Weights(version))


class Sampler:
    """Algorithm 1's first loop, one trajectory per ``step``: wait for the trainer where the schedule
    says so, act with the latest published weights, label, store, and report the trajectory's metrics.
    Keeps the run's tallies (counting the trajectories stored before a resume)."""

    def __init__(self, run: _Run) -> None:
        self.run = run
        self.start = run.schedule.stored
        earlier = [run.store.load(run.run_id, index) for index in range(self.start)]
        self.successes = sum(item.success for item in earlier)
        self.interventions = sum(int(item.info.get("interventions", 0)) for item in earlier)
        self.seconds: list[float] = []  # per explored trajectory
        self.acting_version = run.weights.version  # the acting copy starts on the learner's weights
        self.interventions_total = 0
        self.change_pairs: list[tuple[float, float]] = []  # (predicted, realised) Σc of this session's trajectories

    def _wait_for_trainer(self) -> None:
        """The planner needs a trained model; in synchronous mode keep the exact update ratio."""
        schedule, settings = self.run.schedule, self.run.config.schedule
        target = schedule.allowance() if settings.synchronous else settings.pretrain_updates
        if schedule.updates < target:
            self.run.emit({"kind": "status", "message": f"waiting for the trainer ({schedule.updates}/{target})"})
        schedule.wait_for_updates(target, self.run.check_stop)

    def _load_published(self) -> None:
        weights = self.run.weights
        if weights.version != self.acting_version:
            assert weights.weights is not None, "a new version comes with its weights"
            with self.run.lock:
                self.run.acting.load_weights(weights.weights)
                self.acting_version = weights.version

    def step(self, index: int) -> None:
        """Collect, store and report trajectory ``index``."""
        run, config = self.run, self.run.config
        run.check_stop()
        run.schedule.raise_if_failed()
        phase: Phase = "random" if index < config.schedule.random_trajectories else "explore"
        reset_seed = trajectory_seed(config.seed, index) if index == self.start else None
        if phase == "explore":
            self._wait_for_trainer()
        self._load_published()
        actor = trajectory_actor(config, run.acting, phase, index, run.env.action_space.shape[0], run.check_stop)
        started = time.perf_counter()
        trajectory, timings = collect_trajectory(run.env, actor, run.labeller, phase, reset_seed,
                                                 self.interventions_total)
        self.interventions_total = trajectory.info["interventions_total"]
        trajectory.info.update(method=config.method, weights_version=self.acting_version)
        run.store.append(run.run_id, index, trajectory)
        elapsed = time.perf_counter() - started
        run.schedule.trajectory_stored()
        self.successes += int(trajectory.success)
        self.interventions += trajectory.info["interventions"]
        if phase == "explore":
            self.seconds.append(elapsed)
        trajectory_metrics = {**trajectory_metrics_of(trajectory, timings, actor, elapsed),
                              "explore/successes": float(self.successes)}
        if "explore/predicted_change_sum" in trajectory_metrics:
            self.change_pairs.append((trajectory_metrics["explore/predicted_change_sum"],
                                      trajectory_metrics["explore/change_sum"]))
            if len(self.change_pairs) >= 3:
                trajectory_metrics["explore/change_prediction_corr"] = _correlation(self.change_pairs[-25:])
        run.write_metrics(index + 1, trajectory_metrics)
        run.emit({"kind": "trajectory", "done": index + 1, "total": run.total, "index": index, "phase": phase,
                  "success": trajectory.success, "event": trajectory.events.get("event"),
                  "metrics": trajectory_metrics})


def trajectory_metrics_of(trajectory: Trajectory, timings: RolloutTimings, actor: Any, elapsed: float) -> dict[str, float]:
    """The ``explore/``, ``time/`` and ``plan/`` figures of one collected trajectory (a fleet's robots report
    the same ones)."""
    return {
        "explore/change_sum": float(trajectory.change_sum.sum()),
        "explore/change_max": float(trajectory.change_sum.max()),
        "explore/success": float(trajectory.success),
        "explore/interventions": float(trajectory.info["interventions"]),
        "explore/target_motion": float(trajectory.info["target_motion"]),
        "explore/contact_steps": float(trajectory.info["contact_steps"]),
        "explore/reset_miss": float(trajectory.info["reset_miss"]),
        "explore/others_moved": float(len(trajectory.info["others_moved"])),
        "explore/grasp_hold": float(trajectory.info["grasp_hold"]),
        "explore/grasp_pinch": float(trajectory.info["grasp_pinch"]),
        "time/trajectory_s": elapsed,
        **timings.as_metrics(trajectory.length),
        **actor.metrics(),
    }


def _correlation(pairs: list[tuple[float, float]]) -> float:
    """Pearson's r of (predicted, realised) pairs; 0 where either side does not vary."""
    predicted, realised = np.asarray(pairs, dtype=np.float64).T
    if predicted.std() == 0.0 or realised.std() == 0.0:
        return 0.0
    return float(np.corrcoef(predicted, realised)[0, 1])


def _summary(run: _Run, sampler: Sampler) -> dict[str, Any]:
    return {
        "run_id": run.run_id,
        "method": run.config.method,
        "resumed_from": sampler.start,
        "total": run.total,
        "stored": run.store.count(run.run_id),
        "updates": run.schedule.updates,
        "successes": sampler.successes,
        "interventions": sampler.interventions,
        "seconds_per_explored_trajectory": float(np.mean(sampler.seconds)) if sampler.seconds else None,
        "checkpoint": str(run.directory / "checkpoint.pt"),
    }


def trajectory_actor(
    config: ExploreConfig,
    agent: ExplorationAgent,
    phase: str,
    index: int,
    action_dim: int,
    check_stop: Callable[[], None],
) -> Any:
    """The actor of trajectory ``index``: uniform random in the random phase and for ``random``,
    the method's own otherwise; seeded per trajectory so a rerun draws the same numbers."""
    sequence = np.random.SeedSequence([config.seed, index, 7])
    if phase == "random" or agent.method.actor == "random":
        return RandomActor(action_dim, np.random.default_rng(sequence), check_stop)
    generator = torch.Generator(device=agent.device).manual_seed(int(sequence.generate_state(1)[0]))
    return method_actor(agent, generator, check_stop)
