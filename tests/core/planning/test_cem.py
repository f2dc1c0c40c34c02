"""CEM finds better action sequences than random shooting at the same budget, within the action bounds."""

from __future__ import annotations

import pytest
import torch

from core.planning import CEMConfig, plan, random_shooting, shift

HORIZON, ACTIONS = 10, 7


def _tracking_score(target: torch.Tensor):
    """Score of sequences (H, N, A): minus the squared distance of the integrated path to ``target``."""

    def score(actions: torch.Tensor) -> torch.Tensor:
        return -(actions.cumsum(0) - target[:, None]).square().sum((0, 2))

    return score


def _target(seed: int) -> torch.Tensor:
    generator = torch.Generator().manual_seed(seed)
    return (torch.rand(HORIZON, ACTIONS, generator=generator) * 1.6 - 0.8).cumsum(0)


@pytest.mark.parametrize("seed", range(4))
def test_cem_beats_random_shooting_at_equal_budget(seed):
    config = CEMConfig(candidates=256, horizon=HORIZON, iterations=4, elites=32)
    score = _tracking_score(_target(seed))
    cem = plan(score, config, torch.zeros(HORIZON, ACTIONS), generator=torch.Generator().manual_seed(seed))
    shooting = random_shooting(score, HORIZON, ACTIONS, config.evaluations, batch=config.candidates,
                               generator=torch.Generator().manual_seed(seed))
    assert cem.score > shooting.score, (cem.score, shooting.score)
    assert float(score(cem.best[:, None])) == pytest.approx(cem.score)


def test_candidates_stay_inside_the_action_space():
    seen = []

    def score(actions: torch.Tensor) -> torch.Tensor:
        seen.append(actions.clone())
        return actions.sum((0, 2))  # pushes every action to the upper bound

    config = CEMConfig(candidates=64, horizon=4, iterations=3, elites=8, init_std=2.0, max_std=2.0)
    result = plan(score, config, torch.full((4, 2), 3.0), generator=torch.Generator().manual_seed(0))
    candidates = torch.stack(seen)
    assert candidates.shape == (3, 4, 64, 2), candidates.shape
    assert candidates.min() >= -1.0 and candidates.max() <= 1.0
    assert torch.all(result.best == 1.0), result.best
    assert result.actions.min() >= -1.0 and result.actions.max() <= 1.0


def test_the_warm_start_is_kept_when_nothing_beats_it():
    target = _target(7)
    best = torch.diff(target, dim=0, prepend=torch.zeros(1, ACTIONS))
    config = CEMConfig(candidates=32, horizon=HORIZON, iterations=2, elites=4)
    result = plan(_tracking_score(target), config, best, generator=torch.Generator().manual_seed(0))
    assert result.score == pytest.approx(0.0, abs=1e-6)
    torch.testing.assert_close(result.best, best)


@pytest.mark.parametrize("execute", ["mean", "best", "sample"])
def test_the_plan_executed_is_the_refitted_mean_the_best_sequence_or_a_draw(execute):
    config = CEMConfig(candidates=64, horizon=HORIZON, iterations=3, elites=8, execute=execute)
    result = plan(_tracking_score(_target(3)), config, torch.zeros(HORIZON, ACTIONS),
                  generator=torch.Generator().manual_seed(0))
    assert not torch.equal(result.mean, result.best)
    if execute == "sample":
        deviation = (result.actions - result.mean) / result.std
        assert 0.3 < float(deviation.std()) < 3.0 and result.actions.abs().max() <= 1.0, deviation.std()
    else:
        torch.testing.assert_close(result.actions, result.mean if execute == "mean" else result.best)


def test_proposals_are_scored_in_the_first_iteration():
    target = _target(5)
    exact = torch.diff(target, dim=0, prepend=torch.zeros(1, ACTIONS))
    config = CEMConfig(candidates=32, horizon=HORIZON, iterations=1, elites=4, execute="best")
    result = plan(_tracking_score(target), config, torch.zeros(HORIZON, ACTIONS),
                  generator=torch.Generator().manual_seed(0), proposals=exact[:, None])
    assert result.score == pytest.approx(0.0, abs=1e-6)
    torch.testing.assert_close(result.best, exact)


def test_shift_drops_the_executed_action():
    mean = torch.arange(6.0).reshape(3, 2)
    torch.testing.assert_close(shift(mean), torch.tensor([[2.0, 3.0], [4.0, 5.0], [0.0, 0.0]]))
    torch.testing.assert_close(shift(mean, fill=0.5)[-1], torch.tensor([0.5, 0.5]))


def test_config_rejects_more_elites_than_candidates():
    with pytest.raises(AssertionError):
        CEMConfig(candidates=8, elites=16)
