"""The planner's packed rollouts compute what the modules compute: the same imagined states, change,
change-space and latent disagreement as ``WorldModel.imagine`` / ``change`` and the ensembles, for the
same latent samples; bfloat16 packing ranks candidates as float32 does; new weights are picked up."""

from __future__ import annotations

import pytest
import torch

from core.models import ChangeEnsemble, EnsembleConfig, LatentEnsemble, WorldModel, WorldModelConfig
from core.models.rssm import RSSMState
from core.planning import Imagination, Precision, alan, can_compile
from core.planning.cem import CEMConfig


def _networks(seed: int = 0, **overrides):
    torch.manual_seed(seed)
    config = WorldModelConfig.tiny(**overrides)
    model = WorldModel(config).eval()
    # Trained-looking weights: the untrained change head sits at its prior and every candidate looks alike.
    with torch.no_grad():
        for parameter in model.parameters():
            parameter.add_(0.3 * torch.randn_like(parameter))
    change_ensemble = ChangeEnsemble(EnsembleConfig(members=3, hidden_dim=32), config).eval()
    latent_ensemble = LatentEnsemble(EnsembleConfig(members=4, hidden_dim=24, layers=3), config).eval()
    return model, change_ensemble, latent_ensemble


def _start(model: WorldModel, seed: int) -> RSSMState:
    generator = torch.Generator().manual_seed(seed)
    frame = torch.randint(0, 256, (1, 32, 32, 3), dtype=torch.uint8, generator=generator)
    with torch.no_grad():
        return model.obs_step(model.initial(1), torch.zeros(1, model.config.action_dim), frame)


@torch.no_grad()
def _reference(model, change_ensemble, latent_ensemble, start, actions, uniform, origin=None) -> dict[str, torch.Tensor]:
    """The objectives' terms written with the modules' own verbs."""
    count = actions.shape[1]
    first = start.expand(count)
    states = model.imagine(first, actions, uniform)
    taken = RSSMState(torch.cat([first.deter[None], states.deter[:-1]]), torch.cat([first.stoch[None], states.stoch[:-1]]),
                      torch.cat([first.logits[None], states.logits[:-1]]))
    change_taken = torch.cat([model.change(first, origin)[None], model.change(states, origin)[:-1]])
    return {
        "change": model.change(states, origin).mean((-1, -2)).sum(0),
        "change_disagreement": change_ensemble.disagreement(change_taken, taken.stoch, actions).sum(0),
        "latent_disagreement": latent_ensemble.disagreement(model.features(taken), actions).sum(0),
    }


def test_float32_rollout_matches_the_modules():
    model, change_ensemble, latent_ensemble = _networks()
    imagination = Imagination(model, change_ensemble, latent_ensemble)
    generator = torch.Generator().manual_seed(3)
    for seed in range(3):
        start = _start(model, seed)
        actions = torch.rand(6, 40, model.config.action_dim, generator=generator) * 2 - 1
        uniform = torch.rand(6, 40, model.config.stoch_groups, generator=generator)
        expected = _reference(model, change_ensemble, latent_ensemble, start, actions, uniform)
        terms = imagination.terms(start, actions, tuple(expected), uniform)
        assert set(terms) == set(expected)
        for name, value in expected.items():
            assert value.shape == (40,) and value.std() > 0, name  # candidates differ, so the check has teeth
            torch.testing.assert_close(terms[name], value, rtol=1e-4, atol=1e-6, msg=name)


def test_a_change_head_reading_s0_matches_the_modules_and_depends_on_the_origin():
    model, change_ensemble, latent_ensemble = _networks(4, change_from_start=True)
    imagination = Imagination(model, change_ensemble, latent_ensemble)
    generator = torch.Generator().manual_seed(5)
    start, origin, other = _start(model, 0), _start(model, 1), _start(model, 2)
    actions = torch.rand(5, 30, model.config.action_dim, generator=generator) * 2 - 1
    uniform = torch.rand(5, 30, model.config.stoch_groups, generator=generator)
    names = ("change", "change_disagreement")
    expected = _reference(model, change_ensemble, latent_ensemble, start, actions, uniform, origin)
    terms = imagination.terms(start, actions, names, uniform, origin=origin)
    elsewhere = imagination.terms(start, actions, names, uniform, origin=other)
    for name in names:
        torch.testing.assert_close(terms[name], expected[name], rtol=1e-4, atol=1e-6, msg=name)
        assert not torch.allclose(terms[name], elsewhere[name], rtol=1e-3), name  # s_0 is read
    with pytest.raises(AssertionError, match="s_0"):
        imagination.terms(start, actions, ("change",), uniform)
    # Latent disagreement alone never reads the change head, so it needs no origin.
    assert imagination.terms(start, actions, ("latent_disagreement",), uniform)["latent_disagreement"].shape == (30,)


def test_requested_terms_are_independent_of_each_other():
    model, change_ensemble, latent_ensemble = _networks(1)
    imagination = Imagination(model, change_ensemble, latent_ensemble)
    start = _start(model, 5)
    actions = torch.rand(4, 16, model.config.action_dim) * 2 - 1
    uniform = torch.rand(4, 16, model.config.stoch_groups)
    together = imagination.terms(start, actions, ("change", "change_disagreement", "latent_disagreement"), uniform)
    for name, value in together.items():
        torch.testing.assert_close(imagination.terms(start, actions, (name,), uniform)[name], value)


def test_refresh_picks_up_new_weights():
    model, change_ensemble, _ = _networks(2)
    imagination = Imagination(model, change_ensemble)
    start = _start(model, 1)
    actions = torch.rand(3, 8, model.config.action_dim) * 2 - 1
    uniform = torch.rand(3, 8, model.config.stoch_groups)
    before = imagination.terms(start, actions, ("change",), uniform)["change"]
    with torch.no_grad():
        model.change_head[-1].bias.add_(2.0)
    torch.testing.assert_close(imagination.terms(start, actions, ("change",), uniform)["change"], before)
    imagination.refresh()
    after = imagination.terms(start, actions, ("change",), uniform)["change"]
    assert (after > before).all()


def test_bfloat16_ranks_candidates_like_float32():
    model, change_ensemble, _ = _networks(3)
    start = _start(model, 2)
    actions = torch.rand(8, 256, model.config.action_dim) * 2 - 1
    uniform = torch.rand(8, 256, model.config.stoch_groups)
    exact = Imagination(model, change_ensemble).terms(start, actions, ("change",), uniform)["change"]
    rounded = Imagination(model, change_ensemble, bfloat16=True).terms(start, actions, ("change",), uniform)["change"]
    assert rounded.dtype == torch.float32
    ranks = torch.stack([exact.argsort().argsort(), rounded.argsort().argsort()]).float()
    assert torch.corrcoef(ranks)[0, 1] > 0.9
    top = set(exact.topk(32).indices.tolist()) & set(rounded.topk(32).indices.tolist())
    assert len(top) >= 20, len(top)


def test_precision_follows_the_planner_config():
    assert Precision.of(CEMConfig(bfloat16=True)) == Precision(bfloat16=True, shared_noise=True)
    assert Precision.of(CEMConfig(bfloat16=False, compile=True, shared_noise=False)) == Precision(
        bfloat16=False, compile=True)
    model, change_ensemble, _ = _networks(4)
    start = _start(model, 3)
    actions = torch.rand(3, 5, model.config.action_dim) * 2 - 1
    scores = alan(model, change_ensemble, start, precision=Precision.of(CEMConfig(bfloat16=None)))(actions)
    assert scores.shape == (5,) and torch.isfinite(scores).all()


@pytest.mark.slow
@pytest.mark.skipif(not can_compile(), reason="torch.compile on CPU needs a C++ compiler")
def test_compiled_rollout_matches_eager():
    """``CEMConfig.compile`` runs the same arithmetic through torch.compile (needs a C++ compiler)."""
    model, change_ensemble, latent_ensemble = _networks(5)
    start = _start(model, 4)
    actions = torch.rand(3, 8, model.config.action_dim) * 2 - 1
    uniform = torch.rand(3, 8, model.config.stoch_groups)
    terms = ("change", "change_disagreement", "latent_disagreement")
    eager = Imagination(model, change_ensemble, latent_ensemble).terms(start, actions, terms, uniform)
    compiled = Imagination(model, change_ensemble, latent_ensemble, compile=True).terms(start, actions, terms, uniform)
    for name in terms:
        torch.testing.assert_close(compiled[name], eager[name], rtol=1e-4, atol=1e-6, msg=name)


def test_compiling_without_a_compiler_is_a_clear_error(monkeypatch):
    import shutil

    model, change_ensemble, _ = _networks(6)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(RuntimeError, match="C\\+\\+ compiler"):
        Imagination(model, change_ensemble, compile=True)


def test_shared_noise_ranks_equal_candidates_equally_and_steps_cut_the_horizon():
    model, change_ensemble, _ = _networks(4)
    start = _start(model, 3)
    one = torch.rand(6, 1, model.config.action_dim) * 2 - 1
    actions = one.expand(6, 8, -1).contiguous()
    shared = Imagination(model, change_ensemble, shared_noise=True)
    independent = Imagination(model, change_ensemble, shared_noise=False)
    torch.manual_seed(0)
    same = shared.terms(start, actions, ("change", "change_disagreement"))
    assert all(torch.allclose(term, term[:1].expand_as(term)) for term in same.values()), same
    torch.manual_seed(0)
    apart = independent.terms(start, actions, ("change",))["change"]
    assert apart.std() > 0, "independent draws give equal candidates different futures"
    uniform = torch.rand(6, 8, model.config.stoch_groups)
    full = shared.terms(start, actions, ("change",), uniform=uniform)["change"]
    cut = shared.terms(start, actions, ("change",), uniform=uniform, steps=2)["change"]
    first_two = shared.terms(start, actions[:2], ("change",), uniform=uniform[:2])["change"]
    torch.testing.assert_close(cut, first_two)
    assert torch.all(full >= cut)
