"""Goal features: the time-contrastive encoder learns and caches per kitchen; the registry plugs in others."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.goals.contrastive import (
    CachedTimeContrastive,
    TimeContrastiveConfig,
    TimeContrastiveEncoder,
    augment,
    cache_path,
    initial_encoder,
    load_encoder,
    provenance,
    sample_triplets,
    save_encoder,
    state_digest,
    train_encoder,
)
from core.goals.extractor import ExtractorContext, FeatureExtractor
from core.goals.features import PixelFeatures, extractor_names, make_extractor, register_extractor
from core.goals.playdata import PlayDataConfig
from tests.core.goals.synthetic import synthetic_trajectories

TINY = TimeContrastiveConfig(image_size=32, channels=(8, 16, 16), embed_dim=16, steps=60, batch=8,
                             learning_rate=1e-3)
TINY_PLAY = PlayDataConfig(trajectories_per_target=1, episode_length=3, image_size=32)
"""phi's random play at test size: the kitchen's 3 target resets, one trajectory of 3 steps each."""


def _context(data_dir, world_model=None) -> ExtractorContext:
    return ExtractorContext(kitchen="kitchen1", data_dir=data_dir, device=torch.device("cpu"),
                            world_model=world_model)


def test_triplets_respect_the_window_and_put_the_negative_farther():
    rows = sample_triplets(np.array([5, 9, 2]), 200, window=2, rng=np.random.default_rng(0))
    lengths = np.array([5, 9, 2])[rows[:, 0]]
    assert (rows[:, 1:3] < lengths[:, None]).all() and (rows[:, 1:3] >= 0).all()
    near = np.abs(rows[:, 2] - rows[:, 1])
    assert ((near >= 1) & (near <= 2)).all()
    has_negative = rows[:, 3] >= 0
    assert (np.abs(rows[has_negative, 3] - rows[has_negative, 1]) > near[has_negative]).all()
    assert (rows[rows[:, 0] == 2, 3] == -1).all(), "a two-frame trajectory has no farther frame"


def test_augment_keeps_shape_and_range_and_changes_pixels():
    images = torch.rand(6, 3, 32, 32)
    augmented = augment(images, shift=3, jitter=0.3, generator=torch.Generator().manual_seed(0))
    assert augmented.shape == images.shape
    assert augmented.min() >= 0.0 and augmented.max() <= 1.0
    assert not torch.allclose(augmented, images)


def test_training_lowers_the_time_contrastive_loss():
    torch.manual_seed(0)
    encoder = TimeContrastiveEncoder(TINY)
    metadata = train_encoder(encoder, synthetic_trajectories(6, 10, size=32))
    assert metadata["frames"] == 66 and metadata["trajectories"] == 6 and metadata["steps"] == TINY.steps
    assert metadata["loss_last"] < metadata["loss_first"]
    embeddings = encoder.embed(synthetic_trajectories(1, 4, size=32, seed=9)[0])
    assert embeddings.shape == (5, 16) and embeddings.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(embeddings, axis=1), 1.0, atol=1e-5)


def test_the_tcn_extractor_trains_once_on_random_play_then_loads_the_kitchen_cache(tmp_path):
    run_frames = synthetic_trajectories(4, 6, size=32)
    first = CachedTimeContrastive(_context(tmp_path), TINY, data=TINY_PLAY)
    assert first.encoder is None
    first.fit(run_frames)
    path = cache_path(tmp_path, "kitchen1")
    assert path.exists()
    # Trained on the kitchen's random play (3 targets x 1 trajectory of 3 steps), not on the run's 28 frames
    assert first.metadata["kitchen"] == "kitchen1" and first.metadata["frames"] == 3 * 4
    assert first.metadata["provenance"] == provenance("kitchen1", TINY, TINY_PLAY)
    assert first.metadata["provenance"]["data"]["reset_seeds"] == [30_000, 30_001, 30_002]
    assert first.metadata["weights_sha256"] == state_digest(first.encoder)
    second = CachedTimeContrastive(_context(tmp_path), TINY, data=TINY_PLAY)
    assert second.encoder is not None and second.metadata == first.metadata
    second.fit(run_frames)  # loaded from the cache: no retraining, same weights
    frames = run_frames[0]
    np.testing.assert_allclose(first.embed(frames), second.embed(frames), atol=1e-6)
    refit = CachedTimeContrastive(_context(tmp_path), TINY, refit=True, data=TINY_PLAY)
    assert refit.encoder is None


def test_a_cache_of_another_provenance_is_retrained_not_reused(tmp_path):
    import dataclasses

    cached = CachedTimeContrastive(_context(tmp_path), TINY, data=TINY_PLAY)
    cached.fit([])
    other_seeds = dataclasses.replace(TINY_PLAY, seed=40_000)
    other_steps = dataclasses.replace(TINY, steps=TINY.steps + 5)
    previous = cached.metadata["provenance"]
    for config, data in [(TINY, other_seeds), (other_steps, TINY_PLAY)]:
        events = []
        context = ExtractorContext(kitchen="kitchen1", data_dir=tmp_path, device=torch.device("cpu"),
                                   progress=events.append)
        stale = CachedTimeContrastive(context, config, data=data)
        assert stale.encoder is None and stale.stale == previous
        stale.fit([])
        assert any("retraining phi" in event.get("message", "") for event in events)
        assert stale.metadata["provenance"] == provenance("kitchen1", config, data)
        reloaded = CachedTimeContrastive(_context(tmp_path), config, data=data)
        assert reloaded.encoder is not None and reloaded.metadata == stale.metadata
        previous = stale.metadata["provenance"]
    assert CachedTimeContrastive(_context(tmp_path), other_steps, data=TINY_PLAY).metadata["frames"] == 3 * 4
    # An old cache without provenance (trained on a run's data) is never reused either
    save_encoder(initial_encoder(TINY), cache_path(tmp_path, "kitchen1"), {"kitchen": "kitchen1", "frames": 28})
    assert CachedTimeContrastive(_context(tmp_path), TINY, data=TINY_PLAY).encoder is None


def test_phi_is_the_same_whichever_methods_run_reaches_first(tmp_path, monkeypatch):
    """Two runs of different methods reach in one data directory, in both orders: the cached phi's weights
    hash the same, equal to phi trained with no run at all, and the second run's reach reuses the cache."""
    from core.goals import features
    from core.goals.goal import GoalSpec
    from core.goals.reach import ReachConfig, RunContext, retrieve_for_goal
    from core.models import WorldModel
    from core.models.config import WorldModelConfig
    from core.types import Trajectory

    monkeypatch.setitem(features._REGISTRY, "tcn", lambda context: CachedTimeContrastive(context, TINY, data=TINY_PLAY))
    torch.manual_seed(0)
    model = WorldModel(WorldModelConfig.tiny())

    def run(method: str, seed: int) -> RunContext:
        trajectories = []
        for index, frames in enumerate(synthetic_trajectories(3, 4, size=32, seed=seed)):
            steps = len(frames) - 1
            trajectories.append((index, Trajectory(
                frames=frames, actions=np.zeros((steps, 7), np.float32), proprio=np.zeros((steps + 1, 15), np.float32),
                change=np.zeros((steps + 1, 1, 1), bool), change_sum=np.zeros(steps + 1, np.float32),
                object_state=np.zeros((steps + 1, 4), np.float32), phase="explore")))
        return RunContext(run_id=seed, kitchen="kitchen1", target="cabinet", method=method, seed=0, world_model=model,
                          cem=None, labeller=lambda frames: frames, make_env=lambda: None, trajectories=trajectories,
                          data_dir=data_dir)

    goal = GoalSpec(image=synthetic_trajectories(1, 2, size=32, seed=5)[0][-1], kitchen="kitchen1", target="cabinet",
                    source="uploaded")
    digests = []
    for order in (("alan", "random"), ("random", "alan")):
        data_dir = tmp_path / "-".join(order)
        torch.manual_seed(len(digests) + 7)  # the global RNG's state must not matter either
        for method in order:
            events = []
            retrieve_for_goal(goal, run(method, seed={"alan": 1, "random": 2}[method]), ReachConfig(features="tcn"),
                              events.append)
            trained = [event for event in events if event.get("kind") == "features"]
            assert bool(trained) == (method == order[0]), "only the first reach trains phi"
        encoder, metadata = load_encoder(cache_path(data_dir, "kitchen1"))
        assert metadata["weights_sha256"] == state_digest(encoder)
        digests.append(metadata["weights_sha256"])
    assert digests[0] == digests[1]
    alone = CachedTimeContrastive(_context(tmp_path / "no-run"), TINY, data=TINY_PLAY)
    alone.fit([])
    assert alone.metadata["weights_sha256"] == digests[0]


def test_the_registry_builds_the_builtin_and_plugged_in_extractors(tmp_path):
    assert {"tcn", "change", "pixels", "world_model"} <= set(extractor_names())
    pixels = make_extractor("pixels", _context(tmp_path))
    assert isinstance(pixels, FeatureExtractor)
    assert pixels.embed(np.zeros((3, 40, 40, 3), np.uint8)).shape == (3, 16 * 16 * 3)

    class MeanColour:
        name = "mean_colour"

        def fit(self, trajectories):
            pass

        def embed(self, frames):
            return frames.reshape(len(frames), -1, 3).mean(axis=1).astype(np.float32)

    register_extractor("mean_colour", lambda context: MeanColour())
    plugged = make_extractor("mean_colour", _context(tmp_path))
    assert plugged.embed(np.full((2, 8, 8, 3), 10, np.uint8)).tolist() == [[10.0] * 3] * 2
    with pytest.raises(KeyError, match="unknown feature extractor"):
        make_extractor("r3m-not-installed", _context(tmp_path))
    with pytest.raises(ValueError, match="world model"):
        make_extractor("world_model", _context(tmp_path))


def test_world_model_embedding_is_the_encoder_embedding(tmp_path):
    from core.models import WorldModel
    from core.models.config import WorldModelConfig

    torch.manual_seed(0)
    model = WorldModel(WorldModelConfig.tiny())
    extractor = make_extractor("world_model", _context(tmp_path, model))
    frames = synthetic_trajectories(1, 3, size=32)[0]
    embeddings = extractor.embed(frames)
    assert embeddings.shape == (4, model.config.embed_dim)
    with torch.no_grad():
        expected = model.encode(torch.as_tensor(frames)).numpy()
    np.testing.assert_allclose(embeddings, expected, atol=1e-5)


def test_pixel_features_centre_each_image():
    features = PixelFeatures(size=4).embed(np.full((1, 8, 8, 3), 200, np.uint8))
    np.testing.assert_allclose(features, 0.0, atol=1e-6)


def test_feature_training_stops_when_asked(tmp_path):
    from core.types import Cancelled

    calls = iter(range(3))
    context = ExtractorContext(kitchen="kitchen2", data_dir=tmp_path, device=torch.device("cpu"),
                               should_stop=lambda: next(calls, None) is None)
    extractor = CachedTimeContrastive(context, TINY, data=TINY_PLAY)
    with pytest.raises(Cancelled):
        extractor.fit(synthetic_trajectories(3, 4, size=32))
    assert not cache_path(tmp_path, "kitchen2").exists(), "a cancelled fit caches nothing"


def test_change_features_match_what_moved_not_where_the_arm_is(tmp_path):
    """The goal shows the cabinet open with the arm moved away from its reset pose. One trajectory opens the door
    with the arm left at rest, the other moves the arm to the goal's pose and opens nothing. Raw pixels match the
    arm; ``change`` (the run's f_c, measured from the trial's start frame through ``retrieve_for_goal``) matches the
    open door, at the step where it is open."""
    import mujoco

    from core.change import change_images
    from core.change.checkpoints import load_or_train_segmenter
    from core.change.metric import ChangeConfig
    from core.goals.goal import GoalSpec
    from core.goals.reach import ReachConfig, RunContext, retrieve_for_goal
    from core.kitchen import AlanKitchenEnv
    from core.models import WorldModel
    from core.models.config import WorldModelConfig
    from core.types import Trajectory

    size = 64
    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=size)
    try:
        start, info = env.reset(seed=0)
        door = env.objects.qpos_slices[env.objects.labels.index("cabinet")]

        def render() -> np.ndarray:
            mujoco.mj_forward(env.model, env.data)
            return env.render_camera(env.policy_camera, size=size)["rgb"].copy()

        rest = env.get_state()
        env.data.qpos[door] = 0.7
        opened = render()
        env.set_state(rest)
        env.randomize_arm(np.random.default_rng(3), near_objects=True)
        arm_moved = render()
        env.data.qpos[door] = 0.7
        goal_image = render()
    finally:
        env.close()
    segmenter = load_or_train_segmenter(tmp_path)

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, ChangeConfig(), reference="first")

    def trajectory(frames: np.ndarray) -> Trajectory:
        steps = len(frames) - 1
        return Trajectory(frames=frames, actions=np.zeros((steps, 7), np.float32),
                          proprio=np.zeros((steps + 1, 15), np.float32), change=labeller(frames),
                          change_sum=np.zeros(steps + 1, np.float32), object_state=np.zeros((steps + 1, 4), np.float32))

    torch.manual_seed(0)
    run = RunContext(run_id=1, kitchen="kitchen1", target="cabinet", method="random", seed=0,
                     world_model=WorldModel(WorldModelConfig.tiny()), cem=None, labeller=labeller,
                     make_env=lambda: AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=size),
                     trajectories=[(0, trajectory(np.stack([start, opened]))),
                                   (1, trajectory(np.stack([start, arm_moved])))],
                     data_dir=tmp_path)
    goal = GoalSpec(image=goal_image, kitchen="kitchen1", target="cabinet", source="uploaded")
    by_pixels, _ = retrieve_for_goal(goal, run, ReachConfig(features="pixels"))
    assert by_pixels[0].trajectory == 1, "frame-wise pixels match the arm's pose"
    by_change, name = retrieve_for_goal(goal, run, ReachConfig(features="change"))
    assert name == "change"
    assert (by_change[0].trajectory, by_change[0].step) == (0, 1), by_change
    assert by_change[0].distance < 1.0 <= by_change[1].distance + 1e-6, "no change is at distance 1 from any goal"

    extractor = make_extractor("change", ExtractorContext(kitchen="kitchen1", data_dir=tmp_path,
                                                          device=torch.device("cpu"), labeller=labeller))
    embedded = extractor.embed(np.stack([start, opened, start]))
    assert embedded.shape == (3, 32 * 32)
    np.testing.assert_allclose(np.linalg.norm(embedded, axis=1), [0.0, 1.0, 0.0], atol=1e-6)
    with pytest.raises(ValueError, match="f_c"):
        make_extractor("change", _context(tmp_path))
