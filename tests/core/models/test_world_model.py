"""The world model learns the pushing world: its loss falls, its change head beats a constant predictor,
its verbs agree with each other, and its training state survives a checkpoint round trip."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from core.models import RSSMState, WorldModel, WorldModelConfig, batch_to_tensors
from tests.core.models.synthetic import pushing_batch

HELD_OUT_SEED = 987_654


def _held_out(config: WorldModelConfig, batch: int = 16, length: int = 10) -> dict[str, torch.Tensor]:
    data = pushing_batch(batch, length, size=config.obs_size, change_size=config.change_size, seed=HELD_OUT_SEED)
    return batch_to_tensors(data, torch.device("cpu"))


def test_loss_falls_on_held_out_sequences(trained_world_model):
    model, history = trained_world_model
    torch.manual_seed(0)
    untrained = WorldModel(model.config).eval()
    data = _held_out(model.config)
    with torch.no_grad():
        torch.manual_seed(1)
        before, before_terms = untrained.loss(data)
        torch.manual_seed(1)
        after, after_terms = model.loss(data)
    assert float(after) < 0.5 * float(before), (before_terms, after_terms)
    assert after_terms["loss/image"] < before_terms["loss/image"], (before_terms, after_terms)
    assert after_terms["loss/change"] < before_terms["loss/change"], (before_terms, after_terms)
    assert all(np.isfinite(list(metrics.values())).all() for metrics in history)


def test_change_head_beats_constant_predictor_on_held_out_sequences(trained_world_model):
    model, _ = trained_world_model
    config = model.config
    training_rate = float(np.mean([pushing_batch(16, 10, size=config.obs_size, seed=seed)["change"].mean()
                                   for seed in range(4)]))
    data = _held_out(config)
    with torch.no_grad():
        torch.manual_seed(2)
        predicted = model.change(model.observe(data["frames"], data["actions"]))
    target = data["change"]
    model_bce = F.binary_cross_entropy(predicted.clamp(1e-6, 1 - 1e-6), target).item()
    constant_bce = F.binary_cross_entropy(torch.full_like(target, training_rate), target).item()
    assert model_bce < 0.9 * constant_bce, (model_bce, constant_bce, training_rate)


def test_observe_equals_online_filtering(trained_world_model):
    model, _ = trained_world_model
    data = _held_out(model.config, batch=3, length=5)
    with torch.no_grad():
        torch.manual_seed(3)
        posterior = model.observe(data["frames"], data["actions"])
        torch.manual_seed(3)
        state = model.obs_step(model.initial(3), torch.zeros(3, 7), data["frames"][0])
        online = [state]
        for t in range(5):
            state = model.obs_step(state, data["actions"][t], data["frames"][t + 1])
            online.append(state)
    online = RSSMState.stack(online)
    assert posterior.shape == (6, 3), posterior.shape
    torch.testing.assert_close(online.deter, posterior.deter)
    torch.testing.assert_close(online.stoch, posterior.stoch)


def test_imagine_rolls_the_prior_forward(trained_world_model):
    model, _ = trained_world_model
    config = model.config
    data = _held_out(config, batch=4, length=6)
    with torch.no_grad():
        start = model.observe(data["frames"], data["actions"])[0]
        imagined = model.imagine(start, data["actions"])
        change = model.change(imagined)
        features = model.features(imagined)
    assert imagined.shape == (6, 4), imagined.shape
    assert change.shape == (6, 4, config.change_size, config.change_size), change.shape
    assert features.shape == (6, 4, config.feature_dim), features.shape
    assert torch.all((change >= 0) & (change <= 1))
    assert torch.all(imagined.stoch.unflatten(-1, (config.stoch_groups, config.stoch_classes)).sum(-1) == 1)


@pytest.mark.parametrize("image_size", [32, 64, 128])
def test_encoder_accepts_any_power_of_two_frame_size(image_size):
    config = WorldModelConfig.tiny()
    model = WorldModel(config)
    frames = torch.randint(0, 256, (3, 2, image_size, image_size, 3), dtype=torch.uint8)
    with torch.no_grad():
        posterior = model.observe(frames, torch.zeros(2, 2, config.action_dim))
    assert posterior.deter.shape == (3, 2, config.deter_dim), posterior.deter.shape


@pytest.mark.parametrize("obs_size", [64, 128])
def test_patch_stem_quarters_the_frame_in_one_layer_and_still_learns(obs_size):
    from core.explore import ExploreConfig

    config = WorldModelConfig.tiny(obs_size=obs_size, stem="patch")
    model = WorldModel(config)
    convs = [layer for layer in model.encoder.convs if isinstance(layer, torch.nn.Conv2d)]
    assert convs[0].kernel_size == (8, 8) and convs[0].stride == (4, 4)
    assert len(convs) == len(WorldModel(WorldModelConfig.tiny(obs_size=obs_size)).encoder.convs) // 2 - 1
    generator = torch.Generator().manual_seed(0)
    batch = {"frames": torch.randint(0, 256, (5, 2, obs_size, obs_size, 3), dtype=torch.uint8, generator=generator),
             "actions": torch.rand(4, 2, config.action_dim, generator=generator) * 2 - 1,
             "change": (torch.rand(5, 2, config.change_size, config.change_size, generator=generator) > 0.9).float()}
    first = model.update(batch)[0]["loss/world_model"]
    for _ in range(10):
        last = model.update(batch)[0]["loss/world_model"]
    assert last < first, (first, last)
    # A run saved before the stem existed loads with the 4x4 / 2 stem it was trained with.
    saved = ExploreConfig().to_dict()
    del saved["world_model"]["stem"]
    assert ExploreConfig.from_dict(saved).world_model.stem == "conv"
    with pytest.raises(AssertionError):
        WorldModelConfig(obs_size=32, stem="patch")


def test_wrong_action_width_is_rejected():
    config = WorldModelConfig.tiny()
    model = WorldModel(config)
    with pytest.raises(AssertionError):
        model.imagine(model.initial(2), torch.zeros(4, 2, config.action_dim + 1))


def test_training_state_round_trip(tmp_path):
    config = WorldModelConfig.tiny()
    torch.manual_seed(0)
    model = WorldModel(config)
    data = batch_to_tensors(pushing_batch(4, 5, size=config.obs_size, seed=5), torch.device("cpu"))
    model.update(data)
    torch.save(model.training_state(), tmp_path / "world_model.pt")

    torch.manual_seed(123)
    restored = WorldModel(config)
    restored.load_training_state(torch.load(tmp_path / "world_model.pt"))
    for name, value in model.state_dict().items():
        torch.testing.assert_close(restored.state_dict()[name], value, msg=name)
    torch.manual_seed(7)
    metrics, _ = model.update(data)
    torch.manual_seed(7)
    restored_metrics, _ = restored.update(data)
    assert metrics == pytest.approx(restored_metrics, rel=1e-5)
    for (name, value), restored_value in zip(model.state_dict().items(), restored.state_dict().values(),
                                             strict=True):
        torch.testing.assert_close(restored_value, value, msg=name)
