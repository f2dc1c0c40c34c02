"""The packed verbs compute what the modules compute, at every size preset: ``WorldModel.packed``'s prior
step and pooled change against ``imagine`` / ``change``, the ensembles' packed disagreement against
their own; so a change of layer layout in ``networks.py`` or ``rssm.py`` cannot silently part them."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from core.explore import resolve
from core.models import (
    ChangeEnsemble,
    EnsembleConfig,
    LatentEnsemble,
    RSSMState,
    WorldModel,
    WorldModelConfig,
)
from core.models.networks import PackedMLP, mlp

PRESETS = {
    **{name: resolve(name).world_model for name in ("smoke", "small", "paper")},
    # Wider than any preset (DreamerV2-like widths), so the packing is not held at one width only.
    "wide": WorldModelConfig(embed_dim=512, deter_dim=256, stoch_groups=32, stoch_classes=16, hidden_dim=256,
                             change_hidden=256),
}


def _perturbed(module: nn.Module, seed: int) -> nn.Module:
    """Trained-looking weights: at initialisation the change head sits at its prior and rows look alike."""
    torch.manual_seed(seed)
    with torch.no_grad():
        for parameter in module.parameters():
            parameter.add_(0.3 * torch.randn_like(parameter))
    return module.eval()


@pytest.fixture(scope="module", params=sorted(PRESETS))
def networks(request):
    config = PRESETS[request.param]
    torch.manual_seed(0)
    model = _perturbed(WorldModel(config), 1)
    ensemble = EnsembleConfig()
    return (model, _perturbed(ChangeEnsemble(ensemble, config), 2), _perturbed(LatentEnsemble(ensemble, config), 3))


def _origin(config: WorldModelConfig) -> RSSMState | None:
    """s_0 (1,) for a change head that reads it (``change_from_start``: the small and paper presets), else None."""
    return _state(config, 1, 99) if config.change_from_start else None


def _state(config: WorldModelConfig, count: int, seed: int) -> RSSMState:
    """A batch of (N,) states with one-hot latents, as the prior samples them."""
    generator = torch.Generator().manual_seed(seed)
    deter = torch.randn(count, config.deter_dim, generator=generator)
    index = torch.randint(0, config.stoch_classes, (count, config.stoch_groups), generator=generator)
    stoch = nn.functional.one_hot(index, config.stoch_classes).float().flatten(-2)
    return RSSMState(deter, stoch, torch.zeros(count, config.stoch_groups, config.stoch_classes))


@torch.no_grad()
def test_packed_world_model_steps_and_pools_change_as_the_modules_do(networks):
    model, change_ensemble, _ = networks
    config = model.config
    packed = model.packed(torch.float32, change_ensemble.config.pooled_size)
    generator = torch.Generator().manual_seed(4)
    state = _state(config, 48, 5)
    origin = _origin(config)
    origin_bias = None if origin is None else packed.origin_bias(origin.features())
    for _ in range(3):  # a few steps, so the states are the model's own
        action = torch.rand(48, config.action_dim, generator=generator) * 2 - 1
        uniform = torch.rand(48, config.stoch_groups, generator=generator)
        expected = model.imagine(state, action[None], uniform[None])[0]
        deter, stoch = packed.imagine_step(state.deter, state.stoch, action, uniform)
        torch.testing.assert_close(deter, expected.deter, rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(stoch, expected.stoch)
        pooled = change_ensemble.pool(model.change(expected, origin))
        assert pooled.std() > 0
        torch.testing.assert_close(packed.pooled_change(deter, stoch, origin_bias), pooled, rtol=1e-4, atol=1e-6)
        state = expected


@torch.no_grad()
def test_packed_ensembles_disagree_as_the_modules_do(networks):
    model, change_ensemble, latent_ensemble = networks
    config = model.config
    state = _state(config, 40, 6)
    action = torch.rand(40, config.action_dim, generator=torch.Generator().manual_seed(7)) * 2 - 1
    pooled = change_ensemble.pool(model.change(state, _origin(config)))
    expected = change_ensemble.pooled_disagreement(pooled, state.stoch, action)
    assert expected.std() > 0
    torch.testing.assert_close(change_ensemble.packed().disagreement(pooled, state.stoch, action), expected,
                               rtol=1e-4, atol=1e-7)
    expected = latent_ensemble.disagreement(model.features(state), action)
    assert expected.std() > 0
    torch.testing.assert_close(latent_ensemble.packed().disagreement(state.deter, state.stoch, action), expected,
                               rtol=1e-4, atol=1e-7)


@torch.no_grad()
def test_bfloat16_packing_keeps_the_sample_and_variance_in_float32(networks):
    model, change_ensemble, _ = networks
    config = model.config
    packed = model.packed(torch.bfloat16, change_ensemble.config.pooled_size)
    state = _state(config, 8, 8)
    action = torch.zeros(8, config.action_dim, dtype=torch.bfloat16)
    deter, stoch = packed.imagine_step(state.deter.bfloat16(), state.stoch.bfloat16(), action,
                                       torch.rand(8, config.stoch_groups))
    assert deter.dtype == stoch.dtype == torch.bfloat16
    assert torch.equal(stoch.float().unflatten(-1, (config.stoch_groups, config.stoch_classes)).sum(-1),
                       torch.ones(8, config.stoch_groups))
    origin = _origin(config)
    pooled = packed.pooled_change(deter, stoch, None if origin is None else packed.origin_bias(origin.features().bfloat16()))
    disagreement = change_ensemble.packed(torch.bfloat16).disagreement(pooled, stoch, action)
    assert disagreement.dtype == torch.float32 and disagreement.shape == (8,)


@pytest.mark.parametrize("layers", [1, 2, 3])
def test_packed_mlp_follows_the_mlp_layout(layers):
    torch.manual_seed(layers)
    network = _perturbed(mlp(12, 16, 5, layers=layers), layers)
    inputs = torch.randn(9, 12)
    with torch.no_grad():
        torch.testing.assert_close(PackedMLP(network, torch.float32)(inputs), network(inputs), rtol=1e-5, atol=1e-6)


def test_a_layer_without_a_packed_form_is_refused():
    with pytest.raises(TypeError, match="no packed form of GELU"):
        PackedMLP(nn.Sequential(nn.Linear(4, 4), nn.GELU()), torch.float32)
