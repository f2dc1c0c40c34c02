"""Goal reaching end to end at smoke scale: explore, store a goal, retrieve, refine, store 10 trials."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from core.goals import ReachConfig, TrialRecord, load_run_context, run_reach, success_table
from core.goals.goal import GoalSpec, encode_png
from core.goals.reach import GoalActor, judge_trial
from core.kitchen.oracle import judge
from core.types import Cancelled, Trajectory

pytestmark = pytest.mark.slow


def _tiny_segmenter(env, data_dir) -> None:
    """Train a tiny m_phi on a few rendered frames (ground-truth robot masks) and put it where the lab
    looks, so neither the loop nor reaching trains the full one."""
    from core.change.checkpoints import model_path
    from core.change.segmenter import SegmenterConfig, save_segmenter
    from core.change.training import TrainConfig, train_segmenter

    rng = np.random.default_rng(0)
    frames, masks = [], []
    env.reset(seed=0)
    for _ in range(12):
        env.randomize_arm(rng, near_objects=bool(rng.integers(2)))
        frames.append(env.render_camera(env.policy_camera, size=32)["rgb"])
        masks.append(env.robot_mask(size=32))
    config = TrainConfig(network=SegmenterConfig(resolution=32, channels=(8, 16, 16)), epochs=2,
                         batch_size=6)
    model, _ = train_segmenter(np.stack(frames), np.stack(masks), config)
    save_segmenter(model, model_path(data_dir), {"command": "tests/core/goals"})


@pytest.fixture(scope="module")
def explored(tmp_path_factory):
    """A finished smoke-preset ``alan`` run on the cabinet, in a fresh store and data directory:
    (engine, store, run id, env, data directory)."""
    from core.explore import explore_config, run_exploration
    from core.kitchen import AlanKitchenEnv
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    data_dir = tmp_path_factory.mktemp("data")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ALAN_TORCH_THREADS", "1")
        config = explore_config("smoke", "kitchen1", "cabinet", "alan", seed=0)
        env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=config.env.image_size,
                             episode_length=config.env.episode_length, reset_mode=config.env.reset_mode)
        _tiny_segmenter(env, data_dir)
        engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
        upgrade(engine)
        store = TrajectoryStore(engine)
        with session_factory(engine)() as session:
            run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke",
                                     config=config.to_dict()).id
        run_exploration(config, store, run_id, data_dir=data_dir, env=env)
        yield engine, store, run_id, env, data_dir
        engine.dispose()
        env.close()


def test_reach_end_to_end_at_smoke_scale_stores_ten_trials(explored):
    from server.services.reach import reach_stored_goal, stored_table
    from storage import crud
    from storage.db import session_factory

    engine, store, run_id, env, data_dir = explored
    run = load_run_context(run_id, store, data_dir=data_dir)
    assert len(run.trajectories) == store.count(run_id) == 4
    # The goal: the last frame of the run's third trajectory, with the object state there.
    source_index, source = run.trajectories[2]
    goal_image, goal_state = np.array(source.frames[-1]), np.array(source.object_state[-1])
    with session_factory(engine)() as session:
        goal_id = crud.create_goal(session, kitchen="kitchen1", target="cabinet", source="captured",
                                   image_png=encode_png(goal_image), object_state=goal_state.tolist()).id
    events = []
    summary = reach_stored_goal(engine, data_dir, goal_id, run_id, ReachConfig(features="pixels"),
                                progress=events.append)

    assert summary["trials"] == 10 and summary["method"] == "alan"
    retrieved = next(event for event in events if event["kind"] == "retrieved")
    assert retrieved["matches"][0] == {"index": source_index, "step": source.length, "distance": pytest.approx(0.0)}
    assert [event["done"] for event in events if event["kind"] == "trial"] == list(range(1, 11))
    with session_factory(engine)() as session:
        trials = crud.list_goal_trials(session, goal_id=goal_id, run_id=run_id)
        assert [trial.trial for trial in trials] == list(range(10))
        assert all(trial.oracle_success is not None and trial.trajectory_id is not None for trial in trials)
        assert sum(trial.oracle_success for trial in trials) == summary["oracle_successes"]
        reach_run = crud.get_run(session, summary["reach_run_id"])
        assert reach_run.config == {"reach": {"source_run": run_id, "goal_id": goal_id}}
        assert reach_run.status == "finished" and reach_run.method == "alan"
        table = stored_table(session)
    assert table["alan"]["cabinet"].trials == 10
    assert store.count(run_id) == 4, "trials never land in the exploration run"
    assert store.count(summary["reach_run_id"]) == 10
    stored = store.get(trials[0].trajectory_id)
    steps = source.length
    assert stored.phase == "goal" and stored.length == steps, "a trial lasts the run's episode length"
    assert stored.info["goal"]["goal_id"] == goal_id and stored.info["goal"]["rank"] == 0
    assert stored.info["goal"]["source_index"] == source_index
    assert stored.change.shape == (steps + 1, *source.change.shape[1:])
    # A second attempt must ask to replace the first one's trial rows.
    with pytest.raises(ValueError, match="already has 10 trials"):
        reach_stored_goal(engine, data_dir, goal_id, run_id, ReachConfig(features="pixels"))


def test_refinement_starts_from_the_retrieved_actions_and_cancels(explored):
    engine, store, run_id, env, data_dir = explored
    run = load_run_context(run_id, store, data_dir=data_dir)
    _, source = run.trajectories[1]
    goal_image = np.array(source.frames[3])
    actor = GoalActor(run.world_model, goal_image, source.actions[:3], run.cem, 0.3, torch.Generator().manual_seed(0),
                      check_stop=lambda: None)
    observation, info = env.reset(seed=5)
    actor.begin(observation, info)
    torch.testing.assert_close(actor.mean, torch.tensor(np.array(source.actions[:3])))
    action, score = actor.act(observation, info)
    assert action.shape == (7,) and -1.0 <= action.min() and action.max() <= 1.0
    assert actor.mean.shape == (2, 7), "the warm start keeps the rest of the plan toward the matched step"
    assert score <= 0.0 and len(actor.distances) == 1

    # should_stop is asked before each trial and before each of its steps: stop when trial 1 would start.
    stop_after = iter(range(1 + source.length))
    goal = GoalSpec(image=goal_image, kitchen="kitchen1", target="cabinet", source="uploaded", goal_id=7)

    class Collect:
        def __init__(self):
            self.results = []

        def record(self, goal, run, result):
            self.results.append(result)
            return len(self.results)

    sink = Collect()
    with pytest.raises(Cancelled):
        run_reach(goal, run, sink, ReachConfig(features="pixels", executions=1),
                  should_stop=lambda: next(stop_after, None) is None)
    assert len(sink.results) == 1
    assert sink.results[0].oracle_success is None, "an uploaded goal is judged by operators"
    assert sink.results[0].trajectory.phase == "goal" and sink.results[0].trajectory.length == source.length


def _trajectory_with_door(angles: list[float]) -> Trajectory:
    """A trajectory whose cabinet door (the target's own state entries) takes the given angles."""
    from core.kitchen.layout import OBJECTS

    steps, width = len(angles) - 1, OBJECTS["cabinet"].state_size
    state = np.zeros((steps + 1, width), np.float32)
    state[:, 0] = angles
    return Trajectory(frames=np.zeros((steps + 1, 8, 8, 3), np.uint8), actions=np.zeros((steps, 7), np.float32),
                      proprio=np.zeros((steps + 1, 15), np.float32), change=np.zeros((steps + 1, 4, 4), bool),
                      change_sum=np.zeros(steps + 1, np.float32), object_state=state, phase="goal")


def test_captured_goals_need_the_goal_event_and_uploaded_ones_get_a_hint():
    from core.kitchen.layout import OBJECTS
    from core.kitchen.oracle import DOOR_ANGLE

    open_state = np.zeros(OBJECTS["cabinet"].state_size, np.float32)
    open_state[0] = 1.2
    image = np.zeros((8, 8, 3), np.uint8)
    captured = GoalSpec(image=image, kitchen="kitchen1", target="cabinet", source="captured", object_state=open_state)
    uploaded = GoalSpec(image=image, kitchen="kitchen1", target="cabinet", source="uploaded")
    opens = _trajectory_with_door([0.0, 0.1, DOOR_ANGLE + 0.05, 0.2])
    assert judge_trial(captured, opens) == (True, "opened"), "reaching the goal state once is a success"
    assert judge_trial(captured, _trajectory_with_door([0.0, DOOR_ANGLE - 0.05, 0.1])) == (False, None)
    closes = _trajectory_with_door([0.8, 0.5, 0.2])
    assert judge_trial(captured, closes) == (False, "closed"), "closing is an event, but not the goal's"
    assert judge_trial(captured, _trajectory_with_door([1.0, 1.1, 1.05])) == (True, None), "began and stayed open"
    assert judge_trial(captured, _trajectory_with_door([1.0, 0.6])) == (False, "closed")
    assert judge_trial(uploaded, closes) == (None, "closed")
    records = [TrialRecord("alan", "cabinet", judge_trial(captured, t)[0]) for t in (opens, closes)]
    assert success_table(records)["alan"]["cabinet"].rate == 0.5


def test_the_cli_stores_an_uploaded_goal_reaches_it_and_prints_the_table(explored, tmp_path, capsys, monkeypatch):
    from server.cli import main
    from server.services.reach import stored_table
    from storage import crud
    from storage.db import session_factory

    engine, store, run_id, env, data_dir = explored
    monkeypatch.setenv("ALAN_DATA", str(data_dir))
    path = tmp_path / "my_goal.png"
    path.write_bytes(encode_png(np.array(store.load(run_id, 3).frames[4])))
    code = main(["reach", "--goal", str(path), "--run", str(run_id), "--features", "pixels", "--top", "1",
                 "--executions", "2", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 2 and summary["success_rate"] is None and summary["oracle_successes"] is None
    assert summary["matches"][0]["index"] == 3 and summary["matches"][0]["step"] == 4
    with session_factory(engine)() as session:
        goal = crud.get_goal(session, summary["goal_id"])
        assert goal.source == "uploaded" and goal.name == "my_goal.png" and goal.object_state is None
        trials = crud.list_goal_trials(session, goal_id=goal.id)
        assert [(trial.trial, trial.oracle_success) for trial in trials] == [(0, None), (1, None)]
        expected = stored_table(session)

    assert main(["reach", "--goal", "capture", "--run", str(run_id), "--features", "pixels", "--top", "1",
                 "--executions", "1", "--json"]) == 0
    captured = json.loads(capsys.readouterr().out)
    assert captured["trials"] == 1 and captured["oracle_successes"] in (0, 1)
    with session_factory(engine)() as session:
        goal = crud.get_goal(session, captured["goal_id"])
        start = store.load(run_id, 0).object_state[0]
        assert goal.source == "captured" and len(goal.object_state) == len(start)
        assert judge("cabinet", start, np.array(goal.object_state))["event"] == "opened", "the goal holds"
        assert crud.list_goal_trials(session, goal_id=goal.id)[0].oracle_success is not None
        expected = stored_table(session)
    with pytest.raises(SystemExit, match="neither a goal id"):
        main(["reach", "--goal", str(tmp_path / "missing.png"), "--run", str(run_id)])

    assert main(["reach", "--table", "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    assert table["alan"]["cabinet"]["trials"] == expected["alan"]["cabinet"].trials
    assert table["alan"]["cabinet"]["judged"] == expected["alan"]["cabinet"].judged


def test_a_perturbed_kitchen_frame_retrieves_its_own_trajectory_first(explored):
    from core.goals.features import PixelFeatures
    from core.goals.knn import retrieve
    from tests.core.goals.synthetic import perturb

    engine, store, run_id, env, _ = explored
    trajectories = [np.array(store.load(run_id, index).frames) for index in range(store.count(run_id))]
    steps = len(trajectories[0]) - 1
    for known, step in [(1, steps), (2, steps - 1), (3, steps)]:
        ranked = retrieve(perturb(trajectories[known][step], seed=step), trajectories, PixelFeatures())
        assert ranked[0].trajectory == known, (known, step, ranked)
