"""Algorithm 1: the sampler (this thread) and the trainer (a second thread) of one exploration run."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import torch

from core.explore.actors import method_actor
from core.explore.agent import ExplorationAgent
from core.explore.checkpoint import load_checkpoint, run_dir, save_checkpoint, save_config
from core.explore.presets import ExploreConfig
from core.explore.rollout import RandomActor, collect_trajectory
from core.explore.trainer import Schedule, Trainer, restore_rng_state, rng_state
from core.runtime import configure_threads, data_dir, select_device
from core.types import Cancelled, ProgressCallback, ReplaySink, ReplaySource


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
    progress: ProgressCallback | None = None,
    should_stop: Callable[[], bool] | None = None,
    metrics: MetricSink | None = None,
    env: Any | None = None,
) -> dict[str, Any]:
    """Explore until the run holds ``config.schedule.total_trajectories`` trajectories; resumable.

    Resumes from ``$ALAN_DATA/runs/<run_id>/checkpoint.pt`` when it exists; trajectories stored after
    that checkpoint are kept and counted (the store's count is the next index). Raises
    ``core.types.Cancelled`` at a safe point (between steps; a partial trajectory is dropped) once
    ``should_stop()`` is true, after saving a checkpoint. ``metrics`` receives every metric as the
    run goes (the CLI and the server write them to the store's Metric table). ``env``, an
    ``AlanKitchenEnv`` built for the config's kitchen, target and sizes, is reused instead of building
    one (it is reset fresh, and left open); building the kitchen and its renderer costs seconds.
    Returns a summary.
    """
    emit = progress or (lambda event: None)
    write_metrics = metrics or (lambda step, values: None)
    configure_threads()
    device = select_device(config.device)
    schedule_config = config.schedule
    total = schedule_config.total_trajectories
    directory = run_dir(run_id)
    save_config(directory, config)

    def check_stop() -> None:
        if should_stop is not None and should_stop():
            raise Cancelled(f"run {run_id} stopped")

    # Set up the kitchen, f_c and the networks (the learner trains, the acting copy plans)
    from core.change import change_images
    from core.change.checkpoints import load_or_train_segmenter
    from core.kitchen import AlanKitchenEnv

    owns_env = env is None
    if env is None:
        env = AlanKitchenEnv(
            kitchen=config.kitchen,
            target=config.target,
            image_size=config.env.image_size,
            episode_length=config.env.episode_length,
            reset_mode=config.env.reset_mode,
        )
    given = (env.kitchen, env.target, env.image_size, env.episode_length, env.reset_mode)
    wanted = (config.kitchen, config.target, config.env.image_size, config.env.episode_length, config.env.reset_mode)
    assert given == wanted, f"the environment {given} does not match the config {wanted}"
    emit({"kind": "status", "message": "loading the robot segmenter"})
    segmenter = load_or_train_segmenter(data_dir(), progress=emit, device=device)

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, config.change, reference="first")

    torch.manual_seed(config.seed)
    learner = ExplorationAgent(config, device)
    acting = ExplorationAgent(config, device)
    trainer_rng = np.random.default_rng([config.seed, 1])
    checkpoint = load_checkpoint(directory)
    updates = 0
    if checkpoint is not None:
        learner.load_training_state(checkpoint["agent"])
        trainer_rng.bit_generator.state = checkpoint["trainer_rng"]
        restore_rng_state(checkpoint["rng"])
        updates = checkpoint["updates"]
    acting.load_weights(learner.weights())

    start = store.count(run_id)
    schedule = Schedule(schedule_config, stored=start, updates=updates)
    lock = threading.Lock()
    published: dict[str, Any] = {"version": 0, "weights": None}

    def publish(weights: dict[str, Any]) -> None:
        published["weights"] = weights
        published["version"] += 1

    def record(step: int, values: dict[str, float]) -> None:
        write_metrics(step, values)
        emit({"kind": "train", "updates": step, "metrics": values})

    def checkpoint_now() -> None:
        with lock:
            payload = {
                "agent": learner.training_state(),
                "trainer_rng": trainer_rng.bit_generator.state,
                "rng": rng_state(),
                "updates": schedule.updates,
                "stored": schedule.stored,
                "config": config.to_dict(),
            }
        path = save_checkpoint(directory, payload)
        emit({"kind": "checkpoint", "step": payload["stored"], "path": str(path.relative_to(data_dir())),
              "metrics": {"updates": payload["updates"]}})

    trainer = Trainer(learner, store, run_id, schedule, trainer_rng, lock, publish, record)
    trainer.start()
    earlier = [store.load(run_id, index) for index in range(start)]
    successes = sum(item.success for item in earlier)
    interventions = sum(int(item.info.get("interventions", 0)) for item in earlier)
    seconds: list[float] = []
    acting_version = interventions_total = 0
    emit({"kind": "start", "done": start, "total": total, "resumed": checkpoint is not None})
    try:
        # The sampler (Algorithm 1, first loop); the trainer thread runs the second.
        for index in range(start, total):
            check_stop()
            schedule.raise_if_failed()
            phase = "random" if index < schedule_config.random_trajectories else "explore"
            reset_seed = trajectory_seed(config.seed, index) if index == start else None
            if phase == "explore":
                # The planner needs a trained model; in synchronous mode keep the exact update ratio.
                target = schedule.allowance() if schedule_config.synchronous else schedule_config.pretrain_updates
                if schedule.updates < target:
                    emit({"kind": "status", "message": f"waiting for the trainer ({schedule.updates}/{target})"})
                schedule.wait_for_updates(target, check_stop)
            if published["version"] != acting_version:
                with lock:
                    acting.load_weights(published["weights"])
                    acting_version = published["version"]
            actor = _actor(config, acting, phase, index, env.action_space.shape[0], check_stop)
            started = time.perf_counter()
            trajectory, timings = collect_trajectory(env, actor, labeller, phase, reset_seed, interventions_total)
            interventions_total = trajectory.info["interventions_total"]
            trajectory.info.update(method=config.method, weights_version=acting_version)
            store.append(run_id, index, trajectory)
            elapsed = time.perf_counter() - started
            schedule.trajectory_stored()
            successes += int(trajectory.success)
            interventions += trajectory.info["interventions"]
            if phase == "explore":
                seconds.append(elapsed)
            trajectory_metrics = {
                "explore/change_sum": float(trajectory.change_sum.sum()),
                "explore/change_max": float(trajectory.change_sum.max()),
                "explore/success": float(trajectory.success),
                "explore/successes": float(successes),
                "explore/interventions": float(trajectory.info["interventions"]),
                "time/trajectory_s": elapsed,
                **timings.as_metrics(trajectory.length),
                **actor.metrics(),
            }
            write_metrics(index + 1, trajectory_metrics)
            emit({"kind": "trajectory", "done": index + 1, "total": total, "index": index, "phase": phase,
                  "success": trajectory.success, "event": trajectory.events.get("event"),
                  "metrics": trajectory_metrics})
            if (index + 1) % schedule_config.checkpoint_every == 0:
                checkpoint_now()
        # Finish the training the last trajectories are owed, so the saved model has seen all the data
        schedule.wait_for_updates(schedule.allowance(), check_stop)
    except Cancelled:
        trainer.stop()
        checkpoint_now()
        emit({"kind": "cancelled", "done": schedule.stored, "total": total})
        raise
    finally:
        trainer.stop()
        if owns_env:
            env.close()
    checkpoint_now()
    summary = {
        "run_id": run_id,
        "method": config.method,
        "resumed_from": start,
        "total": total,
        "stored": store.count(run_id),
        "updates": schedule.updates,
        "successes": successes,
        "interventions": interventions,
        "seconds_per_explored_trajectory": float(np.mean(seconds)) if seconds else None,
        "checkpoint": str(directory / "checkpoint.pt"),
    }
    emit({"kind": "finished", "done": summary["stored"], "total": total, "summary": summary})
    return summary


def _actor(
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
