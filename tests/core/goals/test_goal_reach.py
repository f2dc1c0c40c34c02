"""Goal reaching at smoke scale on an explored run: refinement from the retrieved actions, judging, retrieval."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.goals import ReachConfig, TrialRecord, load_run_context, run_reach, success_table
from core.goals.goal import GoalSpec
from core.goals.reach import GoalActor, judge_trial
from core.types import Cancelled, Trajectory

pytestmark = pytest.mark.slow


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


def test_a_perturbed_kitchen_frame_retrieves_its_own_trajectory_first(explored):
    from core.goals.features import PixelFeatures
    from core.goals.knn import retrieve
    from tests.core.goals.synthetic import perturb

    engine, store, run_id, env, _ = explored
    trajectories = [np.array(store.load(run_id, index).frames) for index in range(store.count(run_id))]
    steps = len(trajectories[0]) - 1
    # Frames of the random phase: at the smoke preset's two updates the planner's refitted mean barely
    # moves the arm (docs/science.md, wave 2, section 3), so an explored frame can look like any start.
    for known, step in [(0, steps), (1, steps), (1, steps - 1)]:
        ranked = retrieve(perturb(trajectories[known][step], seed=step), trajectories, PixelFeatures())
        assert ranked[0].trajectory == known, (known, step, ranked)


def test_change_features_of_a_stored_trajectory_are_its_stored_change(explored):
    """``change`` ranks a run's trajectories from their stored c_t (the run's f_c labelled them when they were
    collected) instead of running the segmenter over their frames again: the same features, read not recomputed,
    for a trajectory that opened the door, once it has been through the store (frames as PNGs, c_t as arrays)."""
    from core.change import change_images
    from core.change.checkpoints import SHIPPED_CHECKPOINT, read_segmenter
    from core.explore.rollout import collect_trajectory
    from core.goals.extractor import ExtractorContext, embed_trajectory
    from core.goals.features import ChangeFeatures, make_extractor
    from core.kitchen import AlanKitchenEnv
    from core.kitchen.experts import expert_policy

    _engine, store, run_id, _env, data_dir = explored
    segmenter = read_segmenter(SHIPPED_CHECKPOINT)[0]  # the fixture's tiny one sees no change at 64²

    calls = []

    def labeller(frames: np.ndarray) -> np.ndarray:
        calls.append(len(frames))
        return change_images(frames, segmenter, reference="first")

    class Expert:
        def begin(self, observation, info):
            self.policy = expert_policy(env)

        def act(self, observation, info):
            return self.policy(observation, info), None

        def metrics(self):
            return {}

    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=64, episode_length=20)
    try:
        opened, _ = collect_trajectory(env, Expert(), labeller, "explore", seed=0)
    finally:
        env.close()
    assert opened.success and opened.change.any(), "the expert opens the door, and its change shows"
    index = store.count(run_id)
    store.append(run_id, index, opened)
    extractor = make_extractor("change", ExtractorContext(kitchen="kitchen1", data_dir=data_dir,
                                                          device=torch.device("cpu"), labeller=labeller))
    assert isinstance(extractor, ChangeFeatures) and extractor.stored_change
    stored = store.load(run_id, index)
    calls.clear()
    read = embed_trajectory(extractor, stored)
    assert calls == [], "read from the store, not recomputed"
    np.testing.assert_array_equal(read, extractor.embed(stored.frames))
    # Without stored_change (a labeller that did not label the store) the frames are measured again.
    other = ChangeFeatures(lambda frames: np.ones((len(frames), 4, 4), dtype=bool))
    np.testing.assert_array_equal(embed_trajectory(other, stored), np.full((len(stored.frames), 16), 0.25))
