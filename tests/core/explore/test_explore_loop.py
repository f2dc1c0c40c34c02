"""Every method runs Algorithm 1 end to end on the smoke preset and stores labelled trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from core.explore import resolve, run_exploration
from core.explore.checkpoint import load_checkpoint, run_dir
from core.explore.loop import trajectory_seed
from core.explore.trainer import Schedule
from core.kitchen import layout as kitchen_layout
from core.types import Cancelled
from storage import crud


def _explore(lab, kitchen, data_dir, method: str, seed: int = 0, **overrides):
    store, sessions, new_run = lab
    run_id = new_run(method, seed)
    config = resolve("smoke", method=method, seed=seed, **overrides)
    events, metrics = [], {}

    def record(step: int, values: dict[str, float]) -> None:
        with sessions() as session:
            crud.log_metrics(session, run_id, step, values)
        metrics.update(values)

    summary = run_exploration(config, store, run_id, data_dir=data_dir, progress=events.append, metrics=record,
                              env=kitchen)
    return run_id, config, summary, events, metrics


@pytest.mark.parametrize("method", ["alan", "ec", "awr", "lexa", "random"])
def test_each_method_explores_end_to_end_on_smoke(lab, kitchen, tmp_path, method):
    store, sessions, _ = lab
    run_id, config, summary, events, metrics = _explore(lab, kitchen, tmp_path, method)
    schedule = config.schedule
    total = schedule.total_trajectories
    assert store.count(run_id) == total == summary["stored"]
    change_size = config.change.change_size
    for index in range(total):
        trajectory = store.load(run_id, index)
        assert trajectory.phase == ("random" if index < schedule.random_trajectories else "explore")
        assert trajectory.length == config.env.episode_length
        assert trajectory.frames.shape[1:] == (config.env.image_size, config.env.image_size, 3)
        assert trajectory.change.shape == (trajectory.length + 1, change_size, change_size)
        assert not trajectory.change[0].any(), "c_0 = f_c(x_0, x_0) is empty"
        np.testing.assert_array_equal(trajectory.change_sum, trajectory.change.reshape(trajectory.length + 1, -1).sum(1))
        assert set(trajectory.events) == {"success", "event", "step"}
        assert trajectory.info["interventions"] >= 0
        # The reset's miss is the first end-effector position's distance from the start the reset aimed at.
        miss = np.linalg.norm(trajectory.proprio[0, :3] - np.asarray(trajectory.info["reset_target"]))
        assert trajectory.info["reset_miss"] == pytest.approx(miss, abs=1e-5)
        # Every object's motion is recorded, the target's agreeing with target_motion, and others_moved names
        # exactly the other objects past their tolerance.
        motions = trajectory.info["object_motion"]
        assert set(motions) == set(kitchen_layout.KITCHENS[kitchen.kitchen])
        assert motions[kitchen.target] == pytest.approx(trajectory.info["target_motion"], abs=1e-5)
        assert trajectory.info["others_moved"] == sorted(
            label for label, motion in motions.items()
            if label != kitchen.target and motion > kitchen_layout.MOVED_TOLERANCE[kitchen_layout.OBJECTS[label].kind])
        planned = trajectory.phase == "explore" and method in ("alan", "ec", "lexa")
        assert (trajectory.predicted_reward is not None) == planned
    # The synchronous smoke schedule keeps the update ratio exactly.
    assert summary["updates"] == Schedule(schedule, stored=total, updates=0).allowance()
    assert metrics["loss/world_model"] > 0
    assert {"explore/change_sum", "explore/successes", "explore/reset_miss", "explore/others_moved", "time/trajectory_s"} <= set(metrics)
    if method in ("alan", "ec", "lexa"):
        assert "time/plan_ms_per_action" in metrics
    with sessions() as session:
        assert "loss/world_model" in crud.metric_names(session, run_id)
    done = [event["done"] for event in events if event["kind"] == "trajectory"]
    assert done == list(range(1, total + 1))
    checkpoint = load_checkpoint(run_dir(tmp_path, run_id))
    assert checkpoint["stored"] == total and checkpoint["updates"] == summary["updates"]
    assert set(checkpoint["agent"]) >= {"world_model"}


def test_random_method_is_reproducible_from_its_seed(lab, kitchen, tmp_path):
    store = lab[0]
    short = {"schedule": {"random_trajectories": 1, "explore_trajectories": 1}}
    first, *_ = _explore(lab, kitchen, tmp_path, "random", seed=11, **short)
    second, *_ = _explore(lab, kitchen, tmp_path, "random", seed=11, **short)
    other, *_ = _explore(lab, kitchen, tmp_path, "random", seed=12, **short)
    for index in range(store.count(first)):
        np.testing.assert_array_equal(store.load(first, index).actions, store.load(second, index).actions)
        np.testing.assert_array_equal(store.load(first, index).frames, store.load(second, index).frames)
    assert not np.array_equal(store.load(first, 0).actions, store.load(other, 0).actions)


def test_should_stop_cancels_at_a_safe_point_and_the_run_resumes(lab, kitchen, tmp_path):
    store, _, new_run = lab
    run_id = new_run("ec")
    config = resolve("smoke", method="ec")
    total = config.schedule.total_trajectories

    def should_stop() -> bool:
        return store.count(run_id) >= 3

    with pytest.raises(Cancelled):
        run_exploration(config, store, run_id, data_dir=tmp_path, should_stop=should_stop, env=kitchen)
    assert store.count(run_id) == 3
    assert load_checkpoint(run_dir(tmp_path, run_id))["stored"] == 3
    summary = run_exploration(config, store, run_id, data_dir=tmp_path, env=kitchen)
    assert summary["resumed_from"] == 3
    assert store.count(run_id) == total
    # Every index once; the kitchen was started fresh at index 0 and again where the run resumed.
    seeds = [store.load(run_id, index).info["reset_seed"] for index in range(total)]
    fresh = {0: trajectory_seed(config.seed, 0), 3: trajectory_seed(config.seed, 3)}
    assert seeds == [fresh.get(index) for index in range(total)]
    # The weights' version counts on across the resume, as the updates do.
    versions = [store.load(run_id, index).info["weights_version"] for index in range(total)]
    assert versions[3] >= versions[2] > 0 and versions == sorted(versions), versions
    assert load_checkpoint(run_dir(tmp_path, run_id))["weights_version"] >= versions[-1]


@pytest.mark.parametrize("method", ["alan", "ec"])
def test_a_change_head_that_reads_s0_explores_end_to_end(lab, kitchen, tmp_path, method):
    """``WorldModelConfig.change_from_start``: the planner hands the trajectory's s_0 to the change head."""
    store = lab[0]
    overrides = {"world_model": {"change_from_start": True}, "schedule": {"batch_length": 5}}
    run_id, config, summary, _, metrics = _explore(lab, kitchen, tmp_path, method, **overrides)
    assert config.world_model.change_from_start
    assert store.count(run_id) == summary["stored"] == config.schedule.total_trajectories
    assert np.isfinite(metrics["explore/predicted_change_sum"]) and metrics["loss/change"] > 0
    with pytest.raises(AssertionError, match="whole trajectories"):
        resolve("smoke", world_model={"change_from_start": True})  # smoke windows are 4 of 5 actions


@pytest.mark.parametrize("initial_mean", ["policy", "previous"])
def test_an_awr_initialised_planner_starts_where_planner_initial_mean_says(initial_mean, monkeypatch):
    """alan's CEM on each step: the trajectory's first step from the AWR policy's imagined actions; later steps
    from them too ("policy", the previous plan shifted scored as a proposal) or from the previous plan shifted
    ("previous", the policy's actions scored as a proposal). lexa always starts from its previous plan."""
    import torch

    from core.explore import actors as actors_module
    from core.explore.agent import ExplorationAgent

    calls = []

    def spy_plan(score_fn, config, mean, generator=None, proposals=None):
        calls.append((mean.clone(), None if proposals is None else proposals.clone()))
        return real_plan(score_fn, config, mean, generator=generator, proposals=proposals)

    real_plan = actors_module.plan
    monkeypatch.setattr(actors_module, "plan", spy_plan)
    policy_plan = torch.full((config_horizon := resolve("smoke").planner.cem.horizon, 1, 7), 0.3)
    for method in ("alan", "lexa"):
        calls.clear()
        config = resolve("smoke", method=method, planner={"initial_mean": initial_mean})
        agent = ExplorationAgent(config, torch.device("cpu"))
        horizon = config.planner.cem.horizon
        assert horizon == config_horizon
        if method == "alan":  # a recognisable policy plan (the real one is drawn through the stochastic prior)
            monkeypatch.setattr(agent.networks["policy"], "imagine_actions", lambda *args: policy_plan)
        actor = actors_module.PlanningActor(agent, torch.Generator().manual_seed(0), lambda: None)
        observation = np.zeros((config.env.image_size,) * 2 + (3,), dtype=np.uint8)
        actor.begin(observation, {"t": 0})
        plans = []
        for step in range(3):
            actor.act(observation, {"t": step})
            plans.append(actor.previous_mean.clone())
        first_mean, first_proposals = calls[0]
        assert first_proposals is None, "nothing else to score on a trajectory's first step"
        torch.testing.assert_close(first_mean, policy_plan[:, 0] if method == "alan" else torch.zeros(horizon, 7))
        for step in (1, 2):
            mean, proposals = calls[step]
            previous = torch.cat([plans[step - 1][1:], torch.zeros_like(plans[step - 1][:1])])
            assert not torch.allclose(previous, policy_plan[:, 0]), "the two starts must be told apart"
            if method == "lexa":
                torch.testing.assert_close(mean, previous)
                assert proposals is None
            elif initial_mean == "policy":
                torch.testing.assert_close(mean, policy_plan[:, 0])
                torch.testing.assert_close(proposals, previous[:, None])
            else:
                torch.testing.assert_close(mean, previous)
                torch.testing.assert_close(proposals, policy_plan)
        actor.begin(observation, {"t": 0})
        actor.act(observation, {"t": 0})
        assert calls[-1][1] is None, "a new trajectory starts afresh"


def test_planner_initial_mean_is_checked():
    with pytest.raises(ValueError, match="planner.initial_mean must be"):
        resolve("smoke", planner={"initial_mean": "shifted"})
