"""Algorithm 1's training loop as a thread: updates the networks from the store and publishes weights."""

from __future__ import annotations

import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from core.explore.presets import ScheduleConfig
from core.types import ReplaySource


class Schedule:
    """The shared counters of the two loops, guarded by one condition variable.

    ``allowance(stored)`` is how many updates the trainer may have made once ``stored`` trajectories
    are in the store: none before the random phase is complete, then ``pretrain_updates`` plus
    ``updates_per_trajectory`` for every trajectory after it (the update ratio).
    """

    def __init__(self, config: ScheduleConfig, stored: int, updates: int) -> None:
        self.config = config
        self.condition = threading.Condition()
        self.stored = stored
        self.updates = updates
        self.stopping = False
        self.error: BaseException | None = None

    def allowance(self, stored: int | None = None) -> int:
        stored = self.stored if stored is None else stored
        start = max(1, self.config.random_trajectories)
        if stored < start:
            return 0
        return self.config.pretrain_updates + self.config.updates_per_trajectory * (stored - start)

    def trajectory_stored(self) -> None:
        with self.condition:
            self.stored += 1
            self.condition.notify_all()

    def wait_for_updates(self, target: int, should_stop: Callable[[], None]) -> None:
        """Block the sampler until the trainer has made ``target`` updates (or failed)."""
        with self.condition:
            while self.updates < target and self.error is None:
                self.condition.wait(timeout=0.2)
                should_stop()
        self.raise_if_failed()

    def raise_if_failed(self) -> None:
        if self.error is not None:
            raise RuntimeError("the trainer thread failed") from self.error


class Trainer(threading.Thread):
    """Updates the learner's networks from ``source`` while the sampler collects.

    Each update draws one time-major batch from the store and calls ``learner.train_step``; every
    ``awr_every`` updates the AWR policy is refit on the top ``awr_top_n`` trajectories by change
    (Algorithm 1's S_D); every ``publish_every`` updates the weights are published for the sampler and
    the averaged metrics handed to ``record``. ``lock`` is held during an update so that a checkpoint
    sees a consistent state.
    """

    def __init__(
        self,
        learner: Any,
        source: ReplaySource,
        run_id: int,
        schedule: Schedule,
        rng: np.random.Generator,
        lock: threading.Lock,
        publish: Callable[[dict[str, Any]], None],
        record: Callable[[int, dict[str, float]], None],
    ) -> None:
        super().__init__(name=f"alan-trainer-{run_id}", daemon=True)
        self.learner = learner
        self.source = source
        self.run_id = run_id
        self.schedule = schedule
        self.rng = rng
        self.lock = lock
        self.publish = publish
        self.record = record
        self._sums: dict[str, float] = defaultdict(float)
        self._counts: dict[str, int] = defaultdict(int)

    def run(self) -> None:
        schedule = self.schedule
        try:
            while True:
                with schedule.condition:
                    while not schedule.stopping and schedule.updates >= schedule.allowance():
                        schedule.condition.wait()
                    if schedule.stopping:
                        return
                    update = schedule.updates
                self._update(update)
                with schedule.condition:
                    schedule.updates += 1
                    schedule.condition.notify_all()
        except BaseException as error:  # the sampler re-raises it; a thread cannot raise to its caller
            with schedule.condition:
                schedule.error = error
                schedule.condition.notify_all()

    def stop(self) -> None:
        with self.schedule.condition:
            self.schedule.stopping = True
            self.schedule.condition.notify_all()
        self.join()

    def _update(self, update: int) -> None:
        config = self.schedule.config
        started = time.perf_counter()
        batch = replay_batch(self.source, self.run_id, config, self.rng)
        sampled, sampled_cpu = time.perf_counter(), time.thread_time()
        with self.lock:
            metrics = self.learner.train_step(batch)
            metrics["time/sample_batch_s"] = sampled - started
            metrics["time/update_s"] = time.perf_counter() - sampled
            metrics["time/update_cpu_s"] = time.thread_time() - sampled_cpu
            if self.learner.method.trains_policy and update % config.awr_every == 0:
                policy_started = time.perf_counter()
                top = self.source.top_by_change(self.run_id, config.awr_top_n)
                metrics.update(self.learner.update_policy(top))
                metrics["time/awr_update_s"] = time.perf_counter() - policy_started
        for name, value in metrics.items():
            self._sums[name] += float(value)
            self._counts[name] += 1
        if (update + 1) % config.publish_every == 0 or update + 1 == self.schedule.allowance():
            with self.lock:
                self.publish(self.learner.weights())
            self.record(update + 1, {name: self._sums[name] / self._counts[name] for name in self._sums})
            self._sums.clear()
            self._counts.clear()


def replay_batch(source: ReplaySource, run_id: int, config: ScheduleConfig, rng: np.random.Generator) -> dict[str, Any]:
    """One training batch: the windows drawn uniformly over the run, then ``config.recent_windows`` from its
    ``recent_trajectories`` newest (DreamerV3's replay likewise puts its newest chunks into training batches
    beside uniform ones: ``replay.online``). With none recent, exactly the uniform draw of before (the same
    calls on ``rng``), so a run without the option samples as it always has."""
    recent = config.recent_windows
    if recent == 0:
        return source.sample(run_id, config.batch_size, config.batch_length, rng)
    parts = []
    if recent < config.batch_size:
        parts.append(source.sample(run_id, config.batch_size - recent, config.batch_length, rng))
    parts.append(source.sample(run_id, recent, config.batch_length, rng, newest=config.recent_trajectories))
    return {key: np.concatenate([part[key] for part in parts], axis=1) for key in parts[0]}


def rng_state() -> dict[str, Any]:
    """Torch's global RNG state, for checkpoints."""
    return {"torch": torch.get_rng_state()}


def restore_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
