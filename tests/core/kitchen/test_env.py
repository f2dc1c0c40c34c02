"""AlanKitchenEnv's contract: spaces, info, cameras, masks, determinism, state snapshots, resets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from core.kitchen import ENV_ID, KITCHENS, layout

from .conftest import IMAGE_SIZE


def test_registered_with_the_kitchen_and_target_kwargs():
    import core.kitchen  # noqa: F401 - registers on import

    assert gym.spec(ENV_ID).entry_point == "core.kitchen.env:AlanKitchenEnv"
    assert KITCHENS == {"kitchen1": ("cabinet", "knife", "pan"), "kitchen2": ("shelf", "pot", "fridge")}
    with pytest.raises(AssertionError, match="targets"):
        gym.make(ENV_ID, kitchen="kitchen1", target="pot")


def test_gym_make_gives_a_working_wrapped_env():
    env = gym.make(ENV_ID, kitchen="kitchen2", target="pot", image_size=32, episode_length=3)
    try:
        observation, _ = env.reset(seed=0)
        assert observation.shape == (32, 32, 3)
        for _ in range(3):
            observation, _, _, truncated, info = env.step(env.action_space.sample())
        assert truncated and info["t"] == 3 and env.observation_space.contains(observation)
    finally:
        env.close()


@pytest.mark.parametrize("kitchen, target, state_size", [("kitchen1", "knife", 15), ("kitchen2", "pot", 9)])
def test_reset_and_step_contract(kitchen_envs, kitchen, target, state_size):
    env = kitchen_envs(kitchen, target)
    assert env.observation_space.shape == (IMAGE_SIZE, IMAGE_SIZE, 3)
    assert env.action_space.shape == (7,) and env.action_space.dtype == np.float32
    observation, info = env.reset(seed=1)
    assert observation.shape == (IMAGE_SIZE, IMAGE_SIZE, 3) and observation.dtype == np.uint8
    assert info["proprio"].shape == (15,) and info["proprio"].dtype == np.float32
    assert info["object_state"].shape == (state_size,) and info["object_state"].dtype == np.float32
    assert info["events"] == {"success": False, "event": None}
    assert info["reset_target"].shape == (3,) and info["t"] == 0 and info["interventions"] == 0
    rng = np.random.default_rng(0)
    for t in range(1, env.episode_length + 1):
        observation, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        assert reward == 0.0 and terminated is False
        assert truncated == (t == env.episode_length), (t, truncated)
        assert info["t"] == t
        assert np.all(np.isfinite(info["proprio"])) and np.all(np.isfinite(info["object_state"]))
    assert env.policy_camera in env.cameras and len(env.cameras) == 2


def test_actions_move_the_end_effector_up_to_five_centimetres(kitchen_envs):
    env = kitchen_envs("kitchen1", "knife")
    env.reset(seed=0)
    for axis in range(3):
        start = env.ee_position()
        action = np.zeros(7, dtype=np.float32)
        action[axis], action[6] = 1.0, -1.0
        env.advance(action)
        env.advance(np.zeros(7, dtype=np.float32))
        moved = env.ee_position() - start
        assert 0.025 < moved[axis] < 0.055, (axis, moved)
        assert np.linalg.norm(np.delete(moved, axis)) < 0.5 * moved[axis], (axis, moved)


def test_cameras_depth_segmentation_and_masks(kitchen_envs):
    env = kitchen_envs("kitchen2", "fridge")
    env.reset(seed=0)
    for camera in env.cameras:
        frame = env.render_camera(camera, size=(40, 56), depth=True, segmentation=True)
        assert frame["rgb"].shape == (40, 56, 3) and frame["rgb"].dtype == np.uint8
        assert frame["depth"].shape == (40, 56) and frame["depth"].dtype == np.float32
        assert 0.3 < frame["depth"].min() and np.median(frame["depth"]) < 5.0  # sky reads the far plane
        assert frame["segmentation"].shape == (40, 56) and frame["segmentation"].max() < env.model.ngeom
    robot = env.robot_mask(size=64)
    masks = env.object_masks(size=64)
    assert robot.dtype == bool and 20 < robot.sum() < robot.size // 2
    assert list(masks) == list(KITCHENS["kitchen2"])
    for label, mask in masks.items():
        assert mask.shape == (64, 64) and mask.any(), label
        assert not (mask & robot).any(), label
    pretty = env.render_camera(env.policy_camera, size=48, pretty=True)["rgb"]
    assert pretty.shape == (48, 48, 3)


def rollout(env, seed: int, steps: int = 5) -> np.ndarray:
    observation, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed + 100)
    frames = [observation]
    for _ in range(steps):
        frames.append(env.step(rng.uniform(-1, 1, 7).astype(np.float32))[0])
    return np.stack(frames)


def test_same_seed_and_actions_give_the_same_frames(kitchen_envs):
    env = kitchen_envs("kitchen1", "pan")
    first, second = rollout(env, 3), rollout(env, 3)
    assert np.array_equal(first, second)
    assert not np.array_equal(first[-1], first[0]), "random actions should change the view"


def test_get_state_and_set_state_replay_exactly(kitchen_envs):
    env = kitchen_envs("kitchen2", "shelf")
    env.reset(seed=0)
    env.step(np.full(7, 0.4, dtype=np.float32))
    snapshot = env.get_state()
    actions = np.random.default_rng(1).uniform(-1, 1, (4, 7)).astype(np.float32)
    first = [env.step(action) for action in actions]
    env.set_state(snapshot)
    second = [env.step(action) for action in actions]
    for (obs_a, _, _, _, info_a), (obs_b, _, _, _, info_b) in zip(first, second, strict=True):
        assert np.array_equal(obs_a, obs_b)
        assert np.array_equal(info_a["object_state"], info_b["object_state"]) and info_a["t"] == info_b["t"]


def test_objects_persist_between_episodes_unless_all_objects_mode(kitchen_envs):
    env = kitchen_envs("kitchen1", "cabinet")
    env.reset(seed=0)
    door = env.objects.qpos_slices[0]
    env.data.qpos[door] = 0.9
    env.reset()
    assert env.data.qpos[door][0] == pytest.approx(0.9, abs=0.05), "an opened cabinet starts the next one open"
    env.reset_mode = "all_objects"
    try:
        env.reset()
        assert env.data.qpos[door][0] == pytest.approx(0.0, abs=0.01)
    finally:
        env.reset_mode = "prior"


def test_a_seeded_reset_starts_as_a_new_environment_would(kitchen_envs):
    """What earlier episodes left behind (a detection made with the door 4 mm open, within the tolerance that
    reuses it) must not shift a seeded reset's start: the in-process grid reuses one kitchen across runs."""
    import mujoco

    from core.kitchen import AlanKitchenEnv

    fresh = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=IMAGE_SIZE)
    try:
        expected, _ = fresh.reset(seed=0)
        expected_qpos = fresh.data.qpos.copy()
    finally:
        fresh.close()
    env = kitchen_envs("kitchen1", "cabinet")
    env.reset(seed=0)
    door = env.objects.qpos_slices[0]
    for opening in (-0.2, -0.004):  # each moved far enough from the last detection to detect again
        env.data.qpos[door] = opening
        mujoco.mj_forward(env.model, env.data)
        env.reset()
    observation, info = env.reset(seed=0)
    np.testing.assert_array_equal(env.data.qpos, expected_qpos)
    np.testing.assert_array_equal(observation, expected)
    assert info["interventions"] == 0


@pytest.mark.parametrize("target, move", [("knife", (0.0, 0.0, -1.3)), ("pan", (0.0, -0.2, -0.3))])
def test_unrecoverable_objects_are_restored_and_counted(kitchen_envs, target, move):
    env = kitchen_envs("kitchen1", "knife")
    env.reset(seed=0)
    index = env.objects.labels.index(target)
    slot = env.objects.qpos_slices[index]
    initial = env.data.qpos[slot].copy()
    env.data.qpos[slot.start:slot.start + 3] += np.array(move)  # on the floor / off its peg
    _, info = env.reset()
    assert info["interventions"] == 1
    assert np.allclose(env.data.qpos[slot][:3], initial[:3], atol=0.02)
    _, info = env.reset()
    assert info["interventions"] == 1, "nothing else needed restoring"


# Where seed 0's random play left the knife (docs/science.md §21): tipped on its side against the back wall,
# inside the old "out of reach" box but where the arm cannot get to it (the reset fell 10-30 cm short).
KNIFE_AGAINST_THE_WALL = np.array([-0.227, 0.879, 1.632, 0.567, 0.383, 0.649, -0.334])


def test_a_target_the_reset_cannot_reach_is_put_back(kitchen_envs):
    import mujoco

    env = kitchen_envs("kitchen1", "knife")
    _, start = env.reset(seed=0)
    knife = env.objects.qpos_slices[env.objects.labels.index("knife")]
    initial = env.data.qpos[knife].copy()
    env.data.qpos[knife] = KNIFE_AGAINST_THE_WALL
    mujoco.mj_forward(env.model, env.data)
    _, info = env.reset()
    assert info["interventions"] == 1
    np.testing.assert_allclose(env.data.qpos[knife][:3], initial[:3], atol=0.005)
    np.testing.assert_allclose(info["proprio"][:3], info["reset_target"], atol=0.02)
    np.testing.assert_allclose(info["reset_target"], start["reset_target"], atol=0.03)


def test_a_moved_target_the_reset_still_reaches_stays_where_it_is(kitchen_envs):
    import mujoco

    env = kitchen_envs("kitchen1", "knife")
    _, start = env.reset(seed=0)
    knife = env.objects.qpos_slices[env.objects.labels.index("knife")]
    env.data.qpos[knife.start:knife.start + 2] += np.array([-0.12, 0.08])  # slid along the stove top
    mujoco.mj_forward(env.model, env.data)
    moved = env.data.qpos[knife].copy()
    _, info = env.reset()
    assert info["interventions"] == 0
    np.testing.assert_allclose(env.data.qpos[knife], moved, atol=0.005)
    np.testing.assert_allclose(info["proprio"][:3], info["reset_target"], atol=0.02)
    assert info["reset_target"][0] < start["reset_target"][0] - 0.09, "the reset followed the knife"


def test_workspace_reset_mode_starts_inside_the_workspace(kitchen_envs):
    env = kitchen_envs("kitchen2", "pot")
    env.reset_mode = "workspace"
    try:
        targets = []
        for seed in range(3):
            _, info = env.reset(seed=seed)
            targets.append(info["reset_target"])
            assert np.all(info["reset_target"] >= layout.WORKSPACE_LOW) and np.all(
                info["reset_target"] <= layout.WORKSPACE_HIGH)
            assert np.linalg.norm(env.ee_position() - info["reset_target"]) < 0.03
        assert np.ptp(np.stack(targets), axis=0).max() > 0.05, "starts should vary"
    finally:
        env.reset_mode = "prior"


def test_randomize_objects_and_arm_give_valid_scenes(kitchen_envs):
    rng = np.random.default_rng(0)
    for kitchen, target in (("kitchen1", "knife"), ("kitchen2", "pot")):
        env = kitchen_envs(kitchen, target)
        env.reset(seed=0)
        states = []
        for _ in range(2):
            env.randomize_objects(rng)
            env.randomize_arm(rng, near_objects=True)
            state = env.objects.object_state(env.data)
            states.append(state)
            assert np.all(np.isfinite(state))
            for label in env.objects.labels:
                assert not env.objects.needs_intervention(env.data, label) or label == "pan", label
            assert env.robot_mask(size=32).any()
            env.randomize_arm(rng, near_objects=False)
            assert np.all(env.ee_position() > layout.WORKSPACE_LOW - 0.15)
        assert not np.allclose(states[0], states[1])


def test_a_pot_pushed_past_the_workspace_edge_is_restored(kitchen_envs):
    env = kitchen_envs("kitchen2", "pot")
    env.reset(seed=0)
    slot = env.objects.qpos_slices[env.objects.labels.index("pot")]
    initial = env.data.qpos[slot].copy()
    env.data.qpos[slot.start + 1] = layout.WORKSPACE_HIGH[1] + 0.03  # against the back, beyond the hand's reach
    assert env.objects.needs_intervention(env.data, "pot")
    _, info = env.reset()
    assert info["interventions"] == 1
    assert np.allclose(env.data.qpos[slot][:3], initial[:3], atol=0.02)
    env.data.qpos[slot.start + 1] = layout.WORKSPACE_HIGH[1] - 0.05  # pushed back, still reachable
    assert not env.objects.needs_intervention(env.data, "pot")
