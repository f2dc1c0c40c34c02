"""The update-ratio schedule, trainer failures, per-trajectory seeds and atomic checkpoints."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import torch

from core.explore.agent import ExplorationAgent
from core.explore.checkpoint import load_checkpoint, load_config, run_dir, save_checkpoint, save_config
from core.explore.loop import trajectory_seed
from core.explore.presets import ScheduleConfig, resolve
from core.explore.trainer import Schedule, Trainer, replay_batch
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore


def test_allowance_waits_for_the_random_phase_then_keeps_the_ratio():
    config = ScheduleConfig(random_trajectories=3, pretrain_updates=5, updates_per_trajectory=2)
    schedule = Schedule(config, stored=0, updates=0)
    assert [schedule.allowance(stored) for stored in range(6)] == [0, 0, 0, 5, 7, 9]
    schedule.trajectory_stored()
    assert schedule.stored == 1 and schedule.allowance() == 0


def test_trajectory_seeds_depend_on_run_seed_and_index_only():
    assert trajectory_seed(0, 3) == trajectory_seed(0, 3)
    seeds = {trajectory_seed(seed, index) for seed in range(3) for index in range(50)}
    assert len(seeds) == 150


def test_checkpoint_and_config_round_trip(tmp_path):
    directory = run_dir(tmp_path, 7)
    assert directory == tmp_path / "runs" / "7"
    assert load_checkpoint(directory) is None
    config = resolve("smoke", method="ec", seed=5)
    save_config(directory, config)
    assert load_config(directory) == config
    payload = {"updates": 4, "weights": {"w": torch.arange(3.0)}}
    save_checkpoint(directory, payload)
    save_checkpoint(directory, {**payload, "updates": 5})
    loaded = load_checkpoint(directory)
    assert loaded["updates"] == 5 and torch.equal(loaded["weights"]["w"], torch.arange(3.0))
    assert sorted(path.name for path in directory.iterdir()) == ["checkpoint.pt", "config.json"]


def test_a_failing_trainer_surfaces_in_the_sampler(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        run_id = crud.create_run(session, kitchen="kitchen1", target="knife", method="ec", preset="smoke").id
    config = resolve("smoke", method="ec")
    # The schedule believes the random phase is stored, but the store is empty: sampling must fail.
    schedule = Schedule(config.schedule, stored=config.schedule.random_trajectories, updates=0)
    learner = ExplorationAgent(config, torch.device("cpu"))
    trainer = Trainer(learner, TrajectoryStore(engine), run_id, schedule, np.random.default_rng(0), threading.Lock(),
                      publish=lambda weights: None, record=lambda step, values: None)
    trainer.start()
    with pytest.raises(RuntimeError, match="trainer thread failed") as failure:
        schedule.wait_for_updates(1, lambda: None)
    assert isinstance(failure.value.__cause__, ValueError)
    trainer.stop()
    engine.dispose()


def test_a_batch_mixes_the_newest_trajectories_as_configured_and_samples_as_before_without(tmp_path):
    from tests.storage.factories import make_trajectory

    engine = make_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        run_id = crud.create_run(session, kitchen="kitchen1", target="knife", method="alan", preset="smoke").id
    store, data = TrajectoryStore(engine), np.random.default_rng(0)
    for index in range(12):
        store.append(run_id, index, make_trajectory(data, steps=4))
    actions = [store.load(run_id, index).actions for index in range(12)]

    def indices(batch):
        return [next(i for i, a in enumerate(actions) if np.array_equal(a, batch["actions"][:, column]))
                for column in range(batch["actions"].shape[1])]

    uniform = ScheduleConfig(batch_size=16, batch_length=4)
    assert uniform.recent_windows == 0
    np.testing.assert_array_equal(  # no option: the very draws (and generator state) of the store's own sample
        replay_batch(store, run_id, uniform, np.random.default_rng(3))["frames"],
        store.sample(run_id, 16, 4, np.random.default_rng(3))["frames"])
    mixed = ScheduleConfig(batch_size=16, batch_length=4, recent_fraction=0.25, recent_trajectories=3)
    assert mixed.recent_windows == 4
    drawn = [indices(replay_batch(store, run_id, mixed, np.random.default_rng(seed))) for seed in range(20)]
    assert all(set(batch[12:]) <= {9, 10, 11} for batch in drawn)
    assert set().union(*(batch[:12] for batch in drawn)) == set(range(12))  # the rest stays uniform over the run
    only = ScheduleConfig(batch_size=16, batch_length=4, recent_fraction=1.0, recent_trajectories=2)
    assert set(indices(replay_batch(store, run_id, only, np.random.default_rng(4)))) <= {10, 11}
    for bad in ({"recent_fraction": -0.1}, {"recent_fraction": 1.5}, {"recent_trajectories": 0}):
        with pytest.raises(ValueError, match="schedule.recent_"):
            ScheduleConfig(**bad)
