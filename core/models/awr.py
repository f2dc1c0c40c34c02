"""The biasing policy: a Gaussian on world-model features trained by advantage-weighted regression."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from core.models.config import AWRConfig
from core.models.networks import mlp
from core.models.rssm import RSSMState
from core.models.world_model import WorldModel


def discounted_returns(rewards: torch.Tensor, bootstrap: torch.Tensor, discount: float) -> torch.Tensor:
    """Monte Carlo returns of rewards (L, B), bootstrapped with the value of the last state (B,) -> (L, B)."""
    assert rewards.ndim == 2 and bootstrap.shape == rewards.shape[1:], (rewards.shape, bootstrap.shape)
    returns = []
    running = bootstrap
    for t in reversed(range(rewards.shape[0])):
        running = rewards[t] + discount * running
        returns.append(running)
    return torch.stack(returns[::-1])


class AWRPolicy(nn.Module):
    """pi(a_t | s_t): a tanh-mean Gaussian on world-model features, with a value baseline V(s_t).

    Trained by AWR (Peng et al. 2019) on Algorithm 1's S_D, the top N_A stored trajectories by
    sum of c_t: weights exp(A / beta) clipped at ``max_weight``, with A standardised over the batch so
    beta is in units of advantage standard deviations. The reward of step t is the fraction of
    pixels changed at t+1, the quantity the environment-centric objective maximises.
    """

    def __init__(self, config: AWRConfig, feature_dim: int, action_dim: int, device: torch.device | str = "cpu"):
        super().__init__()
        self.config = config
        self.action_dim = action_dim
        self.actor = mlp(feature_dim, config.hidden_dim, 2 * action_dim, layers=2)
        self.value = mlp(feature_dim, config.hidden_dim, 1, layers=2)
        self.device = torch.device(device)
        self.to(self.device)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.learning_rate, eps=1e-5)
        self.value_optimizer = torch.optim.Adam(self.value.parameters(), lr=config.value_learning_rate, eps=1e-5)

    def distribution(self, features: torch.Tensor) -> torch.distributions.Normal:
        mean, raw_std = self.actor(features).chunk(2, -1)
        config = self.config
        std = config.min_std + (config.max_std - config.min_std) * torch.sigmoid(raw_std + 1.0)
        return torch.distributions.Normal(torch.tanh(mean), std)

    def act(self, features: torch.Tensor, sample: bool = False) -> torch.Tensor:
        """Actions (..., A) in [-1, 1]: the mean, or a clipped sample."""
        distribution = self.distribution(features)
        action = distribution.sample() if sample else distribution.mean
        return action.clamp(-1.0, 1.0)

    @torch.no_grad()
    def imagine_actions(self, world_model: WorldModel, start: RSSMState, horizon: int) -> torch.Tensor:
        """Roll the policy through the world model in imagination: start (B,) -> mean actions (H, B, A),
        the initial CEM mean of Algorithm 1."""
        actions = []
        state = start
        for _ in range(horizon):
            action = self.act(world_model.features(state))
            actions.append(action)
            state = world_model.imagine_step(state, action)
        return torch.stack(actions)

    def update(self, features: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor) -> dict[str, float]:
        """One AWR step on sequences from S_D: features (L+1, B, F), actions (L, B, A), rewards (L, B)."""
        steps, batch = actions.shape[:2]
        assert features.shape[:2] == (steps + 1, batch), (features.shape, actions.shape)
        assert rewards.shape == (steps, batch), (rewards.shape, actions.shape)
        features = features.detach()
        config = self.config
        self.train()

        # Value regression towards bootstrapped discounted returns.
        with torch.no_grad():
            returns = discounted_returns(rewards, self.value(features[-1]).squeeze(-1), config.discount)
        values = self.value(features[:-1]).squeeze(-1)
        value_loss = 0.5 * (values - returns).square().mean()
        self.value_optimizer.zero_grad(set_to_none=True)
        value_loss.backward()
        nn.utils.clip_grad_norm_(self.value.parameters(), config.grad_clip)
        self.value_optimizer.step()

        # Advantage weights exp(A / beta), standardised and clipped.
        with torch.no_grad():
            advantages = returns - values.detach()
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-6)
            weights = torch.exp(advantages / config.beta).clamp(max=config.max_weight)

        # Weighted maximum likelihood of the taken actions.
        log_prob = self.distribution(features[:-1]).log_prob(actions.clamp(-0.999, 0.999)).sum(-1)
        actor_loss = -(weights * log_prob).mean()
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward()
        nn.utils.clip_grad_norm_(self.actor.parameters(), config.grad_clip)
        self.actor_optimizer.step()
        return {"loss/awr_actor": actor_loss.item(), "loss/awr_value": value_loss.item(),
                "loss/awr_weight_max": weights.max().item(), "loss/awr_log_prob": log_prob.mean().item()}

    def training_state(self) -> dict[str, Any]:
        return {"model": self.state_dict(), "actor_optimizer": self.actor_optimizer.state_dict(),
                "value_optimizer": self.value_optimizer.state_dict()}

    def load_training_state(self, state: dict[str, Any]) -> None:
        self.load_state_dict(state["model"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.value_optimizer.load_state_dict(state["value_optimizer"])


def change_rewards(change: torch.Tensor) -> torch.Tensor:
    """Stored change labels (L+1, B, C, C) -> AWR rewards (L, B): fraction of pixels changed after each step."""
    return change[1:].float().mean((-1, -2))
