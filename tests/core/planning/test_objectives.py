"""The exploration objectives score every candidate through a trained world model, within their bounds;
ALAN's objective is exactly its two weighted terms; and CEM on environment change finds sequences with
more expected change than random shooting at the same budget, once imagination depends on the actions."""

from __future__ import annotations

import pytest
import torch

from core.models import ChangeEnsemble, EnsembleConfig, LatentEnsemble, batch_to_tensors
from core.planning import (
    CEMConfig,
    ObjectiveWeights,
    alan,
    change_disagreement,
    environment_change,
    latent_disagreement,
    plan,
    random_shooting,
)
from tests.core.models.synthetic import drawer_batch, pushing_batch, trained_drawer_world_model


def _start(model, seed: int):
    """The posterior after the first frame of a pushing trajectory (robot near the object), batch (1,)."""
    data = batch_to_tensors(pushing_batch(1, 1, size=model.config.obs_size, seed=seed), model.device)
    with torch.no_grad():
        return model.observe(data["frames"], data["actions"])[:1, 0]


def test_objectives_score_every_candidate(trained_world_model):
    model, _ = trained_world_model
    config = model.config
    start = _start(model, 11)
    change_ensemble = ChangeEnsemble(EnsembleConfig(members=3, hidden_dim=32), config)
    latent_ensemble = LatentEnsemble(EnsembleConfig(members=3, hidden_dim=32), config)
    actions = torch.rand(5, 9, config.action_dim) * 2 - 1
    functions = {
        "environment_change": environment_change(model, start),
        "change_disagreement": change_disagreement(model, change_ensemble, start),
        "alan": alan(model, change_ensemble, start),
        "latent_disagreement": latent_disagreement(model, latent_ensemble, start),
    }
    for name, score_fn in functions.items():
        scores = score_fn(actions)
        assert scores.shape == (9,), (name, scores.shape)
        assert torch.isfinite(scores).all(), name
        assert (scores >= 0).all(), name
    environment_bound = actions.shape[0]
    assert (functions["environment_change"](actions) <= environment_bound).all()


def test_alan_adds_its_two_terms(trained_world_model):
    model, _ = trained_world_model
    start = _start(model, 12)
    ensemble = ChangeEnsemble(EnsembleConfig(members=3, hidden_dim=32), model.config)
    actions = torch.rand(4, 6, model.config.action_dim) * 2 - 1
    weights = ObjectiveWeights(change=2.0, change_disagreement=5.0)
    scores = []
    for score_fn in (alan(model, ensemble, start, weights), environment_change(model, start),
                     change_disagreement(model, ensemble, start)):
        torch.manual_seed(4)
        scores.append(score_fn(actions))
    torch.testing.assert_close(scores[0], 2.0 * scores[1] + 5.0 * scores[2])


def test_normalised_alan_standardises_each_term_and_keeps_them_for_the_spreads(trained_world_model):
    model, _ = trained_world_model
    start = _start(model, 12)
    ensemble = ChangeEnsemble(EnsembleConfig(members=3, hidden_dim=32), model.config)
    actions = torch.rand(4, 6, model.config.action_dim) * 2 - 1
    objective = alan(model, ensemble, start, ObjectiveWeights(change=1.0, change_disagreement=3.0, normalize=True))
    torch.manual_seed(4)
    scores = objective(actions)
    terms = objective.last_terms

    def standard(term: torch.Tensor) -> torch.Tensor:
        return (term - term.mean()) / (term.std() + 1e-8)

    torch.testing.assert_close(scores, standard(terms["change"]) + 3.0 * standard(terms["change_disagreement"]))
    spreads = objective.spreads()
    assert set(spreads) == {"change", "change_disagreement"}
    assert spreads["change"] == pytest.approx(float(terms["change"].std()))


@pytest.mark.slow
def test_cem_finds_more_expected_change_than_random_shooting_at_equal_budget():
    model, _ = trained_drawer_world_model()
    # CEM as an optimiser of a stochastic objective: independent draws per candidate, its best sequence.
    config = CEMConfig(candidates=128, horizon=6, iterations=4, elites=16, shared_noise=False, execute="best")
    wins, margins = 0, []
    for seed in range(4):
        data = batch_to_tensors(drawer_batch(1, 1, seed=1000 + seed), model.device)
        with torch.no_grad():
            start = model.observe(data["frames"], data["actions"])[:1, 0]
        score_fn = environment_change(model, start)
        torch.manual_seed(seed)
        cem = plan(score_fn, config, torch.zeros(6, 7), generator=torch.Generator().manual_seed(seed))
        shooting = random_shooting(score_fn, 6, 7, config.evaluations, batch=config.candidates,
                                   generator=torch.Generator().manual_seed(seed))
        planned, shot = _expected(score_fn, cem.actions), _expected(score_fn, shooting.actions)
        idle = _expected(score_fn, torch.zeros(6, 7))
        assert planned > 3 * idle, (planned, idle)
        wins += planned > shot
        margins.append(planned - shot)
    assert wins >= 3 and sum(margins) > 0, margins


def _expected(score_fn, actions: torch.Tensor, repeats: int = 128) -> float:
    """Mean score of one sequence (H, A) over ``repeats`` sampled rollouts (the objective is stochastic)."""
    torch.manual_seed(0)
    return float(score_fn(actions[:, None].expand(-1, repeats, -1)).mean())
