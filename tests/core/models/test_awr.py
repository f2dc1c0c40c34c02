"""AWR moves the Gaussian policy towards high-advantage actions and rolls out through the model."""

from __future__ import annotations

import torch

from core.models import AWRConfig, AWRPolicy, change_rewards
from core.models.awr import discounted_returns

FEATURES, ACTIONS = 8, 2


def _bandit(batch: int, generator: torch.Generator):
    """Features (2, B, F), uniform behaviour actions (1, B, A), rewards (1, B) peaking at tanh(W f)."""
    weights = torch.linspace(-1.0, 1.0, FEATURES * ACTIONS).reshape(FEATURES, ACTIONS)
    features = torch.randn(2, batch, FEATURES, generator=generator)
    best = torch.tanh(features[0] @ weights)
    actions = torch.rand(1, batch, ACTIONS, generator=generator) * 2 - 1
    rewards = -(actions[0] - best).square().sum(-1)[None]
    return features, actions, rewards, best


def test_awr_moves_policy_towards_high_advantage_actions():
    torch.manual_seed(0)
    generator = torch.Generator().manual_seed(0)
    policy = AWRPolicy(AWRConfig(hidden_dim=64, beta=0.5, learning_rate=1e-3, value_learning_rate=1e-3),
                       FEATURES, ACTIONS)
    test_features, _, _, test_best = _bandit(512, torch.Generator().manual_seed(99))
    with torch.no_grad():
        before = (policy.act(test_features[0]) - test_best).square().sum(-1).mean()
    for _ in range(200):
        metrics = policy.update(*_bandit(256, generator)[:3])
    with torch.no_grad():
        after = (policy.act(test_features[0]) - test_best).square().sum(-1).mean()
    cloning = test_best.square().sum(-1).mean()  # behaviour cloning of uniform actions predicts 0
    assert after < 0.5 * before, (float(before), float(after))
    assert after < 0.5 * cloning, (float(cloning), float(after))
    assert metrics["loss/awr_weight_max"] <= policy.config.max_weight + 1e-6, metrics


def test_discounted_returns_bootstrap():
    rewards = torch.tensor([[1.0], [0.0], [2.0]])
    returns = discounted_returns(rewards, torch.tensor([10.0]), 0.5)
    torch.testing.assert_close(returns, torch.tensor([[1.0 + 0.5 * (0.0 + 0.5 * (2.0 + 5.0))], [3.5], [7.0]]))


def test_change_rewards_are_the_changed_fraction_after_each_step():
    change = torch.zeros(3, 1, 4, 4)
    change[1, 0, :2] = 1
    change[2, 0] = 1
    torch.testing.assert_close(change_rewards(change), torch.tensor([[0.5], [1.0]]))


def test_policy_imagines_an_action_sequence_through_the_model(trained_world_model):
    model, _ = trained_world_model
    config = model.config
    policy = AWRPolicy(AWRConfig(), config.feature_dim, config.action_dim)
    with torch.no_grad():
        actions = policy.imagine_actions(model, model.initial(3), horizon=6)
        sampled = policy.act(model.features(model.initial(3)), sample=True)
    assert actions.shape == (6, 3, config.action_dim), actions.shape
    assert torch.all(actions.abs() <= 1) and torch.all(sampled.abs() <= 1)


def test_policy_training_state_round_trip(tmp_path):
    torch.manual_seed(0)
    policy = AWRPolicy(AWRConfig(hidden_dim=32), FEATURES, ACTIONS)
    data = _bandit(64, torch.Generator().manual_seed(1))[:3]
    policy.update(*data)
    torch.save(policy.training_state(), tmp_path / "policy.pt")
    torch.manual_seed(1)
    restored = AWRPolicy(AWRConfig(hidden_dim=32), FEATURES, ACTIONS)
    restored.load_training_state(torch.load(tmp_path / "policy.pt"))
    assert policy.update(*data) == restored.update(*data)
