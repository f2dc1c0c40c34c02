"""The recurrent state-space model: GRU deterministic state plus a discrete stochastic latent."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from core.models.config import WorldModelConfig
from core.models.networks import PackedLayerNorm, PackedLinear, PackedMLP


@dataclass
class RSSMState:
    """A batch of model states; every field shares the same leading shape (e.g. (L, B) or (B,)).

    deter (..., D) the GRU state; stoch (..., G*K) the sampled one-hot latent, flattened;
    logits (..., G, K) the logits of the distribution stoch was drawn from.
    """

    deter: torch.Tensor
    stoch: torch.Tensor
    logits: torch.Tensor

    @property
    def shape(self) -> torch.Size:
        return self.deter.shape[:-1]

    def features(self) -> torch.Tensor:
        return torch.cat([self.deter, self.stoch], -1)

    def __getitem__(self, index) -> RSSMState:
        return RSSMState(self.deter[index], self.stoch[index], self.logits[index])

    def detach(self) -> RSSMState:
        return RSSMState(self.deter.detach(), self.stoch.detach(), self.logits.detach())

    def expand(self, count: int) -> RSSMState:
        """A (1,)-batched state repeated to (count,) (for scoring CEM candidates from one start)."""
        assert self.shape == (1,), self.shape
        return RSSMState(self.deter.expand(count, -1), self.stoch.expand(count, -1),
                         self.logits.expand(count, -1, -1))

    def to(self, device: torch.device) -> RSSMState:
        return RSSMState(self.deter.to(device), self.stoch.to(device), self.logits.to(device))

    @staticmethod
    def stack(states: list[RSSMState], dim: int = 0) -> RSSMState:
        return RSSMState(torch.stack([s.deter for s in states], dim), torch.stack([s.stoch for s in states], dim),
                         torch.stack([s.logits for s in states], dim))


class LayerNormGRUCell(nn.Module):
    """DreamerV2's GRU cell: one linear over [input, state], layer-normed, update gate biased to keep state."""

    def __init__(self, input_dim: int, state_dim: int):
        super().__init__()
        self.linear = nn.Linear(input_dim + state_dim, 3 * state_dim, bias=False)
        self.norm = nn.LayerNorm(3 * state_dim)

    def forward(self, inputs: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        reset, candidate, update = self.norm(self.linear(torch.cat([inputs, state], -1))).chunk(3, -1)
        reset = torch.sigmoid(reset)
        candidate = torch.tanh(reset * candidate)
        update = torch.sigmoid(update - 1.0)
        return update * candidate + (1.0 - update) * state

    def packed(self, dtype: torch.dtype = torch.float32) -> PackedGRUCell:
        return PackedGRUCell(PackedLinear.of(self.linear, dtype), PackedLayerNorm.of(self.norm, dtype))


@dataclass
class PackedGRUCell:
    """``LayerNormGRUCell.forward`` on packed weights."""

    linear: PackedLinear
    norm: PackedLayerNorm

    def __call__(self, inputs: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        reset, candidate, update = self.norm(self.linear(torch.cat([inputs, state], -1))).chunk(3, -1)
        candidate = torch.tanh(torch.sigmoid(reset) * candidate)
        update = torch.sigmoid(update - 1.0)
        return update * candidate + (1.0 - update) * state


class RSSM(nn.Module):
    """Dynamics prior p(s_{t+1} | s_t, a_t) and posterior q(s_{t+1} | s_t, a_t, h_{t+1})."""

    def __init__(self, config: WorldModelConfig):
        super().__init__()
        self.config = config
        hidden = config.hidden_dim
        self.input_layer = nn.Sequential(nn.Linear(config.stoch_dim + config.action_dim, hidden),
                                         nn.LayerNorm(hidden), nn.SiLU())
        self.cell = LayerNormGRUCell(hidden, config.deter_dim)
        self.prior_head = nn.Sequential(nn.Linear(config.deter_dim, hidden), nn.LayerNorm(hidden), nn.SiLU(),
                                        nn.Linear(hidden, config.stoch_dim))
        self.posterior_head = nn.Sequential(nn.Linear(config.deter_dim + config.embed_dim, hidden),
                                            nn.LayerNorm(hidden), nn.SiLU(), nn.Linear(hidden, config.stoch_dim))

    def initial(self, batch: int, device: torch.device) -> RSSMState:
        """The all-zeros state that precedes x_0 (the first step's prior is then learned)."""
        config = self.config
        return RSSMState(torch.zeros(batch, config.deter_dim, device=device),
                         torch.zeros(batch, config.stoch_dim, device=device),
                         torch.zeros(batch, config.stoch_groups, config.stoch_classes, device=device))

    def _stochastic(self, raw: torch.Tensor, uniform: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Raw head output (..., G*K) -> (log-probabilities (..., G, K), one-hot sample (..., G*K)).

        Probabilities are mixed with ``unimix`` uniform (every class stays reachable, the KL finite).
        The sample inverts each group's CDF with one uniform number (K times fewer random draws than
        Gumbel-max; CEM samples 512 candidates x 10 steps x 4 iterations), with straight-through
        gradients when training. ``uniform`` (..., G) in [0, 1) fixes the draw (tests); else it is drawn.
        """
        config = self.config
        probs = short_softmax(raw.unflatten(-1, (config.stoch_groups, config.stoch_classes)))
        if config.unimix > 0.0:
            probs = (1.0 - config.unimix) * probs + config.unimix / config.stoch_classes
        if uniform is None:
            uniform = torch.rand(probs.shape[:-1], device=probs.device, dtype=probs.dtype)
        assert uniform.shape == probs.shape[:-1], (uniform.shape, probs.shape)
        index = (probs.cumsum(-1) < uniform.unsqueeze(-1)).sum(-1).clamp_(max=config.stoch_classes - 1)
        one_hot = F.one_hot(index, config.stoch_classes).to(probs.dtype)
        if torch.is_grad_enabled():
            one_hot = one_hot + probs - probs.detach()
        return probs.log(), one_hot.flatten(-2)

    def img_step(self, state: RSSMState, action: torch.Tensor, uniform: torch.Tensor | None = None) -> RSSMState:
        """Prior step: s_t, a_t -> s_{t+1} ~ p(s_{t+1} | s_t, a_t) (``uniform`` as in ``_stochastic``)."""
        assert action.shape == (*state.shape, self.config.action_dim), (action.shape, state.shape)
        deter = self.cell(self.input_layer(torch.cat([state.stoch, action], -1)), state.deter)
        logits, stoch = self._stochastic(self.prior_head(deter), uniform)
        return RSSMState(deter, stoch, logits)

    def posterior(self, prior: RSSMState, embed: torch.Tensor) -> RSSMState:
        """Posterior given the prior step's deterministic state and the next frame's embedding h_{t+1}."""
        assert embed.shape == (*prior.shape, self.config.embed_dim), (embed.shape, prior.shape)
        logits, stoch = self._stochastic(self.posterior_head(torch.cat([prior.deter, embed], -1)))
        return RSSMState(prior.deter, stoch, logits)

    def filter(self, start: RSSMState, actions: torch.Tensor, embeds: torch.Tensor) -> tuple[RSSMState, RSSMState]:
        """Posterior and prior states for every embedding: actions (L, B, A) (the action that led to each
        embedding), embeds (L, B, E) -> (posterior, prior), fields (L, B, ...)."""
        assert actions.shape[:2] == embeds.shape[:2], (actions.shape, embeds.shape)
        posteriors, priors = [], []
        state = start
        for t in range(actions.shape[0]):
            prior = self.img_step(state, actions[t])
            state = self.posterior(prior, embeds[t])
            posteriors.append(state)
            priors.append(prior)
        return RSSMState.stack(posteriors), RSSMState.stack(priors)

    def packed(self, dtype: torch.dtype = torch.float32) -> PackedRSSM:
        """A snapshot of the prior's weights for stepping many candidates at once (see ``PackedRSSM``)."""
        return PackedRSSM(self, dtype)

    def rollout(self, start: RSSMState, actions: torch.Tensor, uniform: torch.Tensor | None = None) -> RSSMState:
        """Prior rollout under actions (H, B, A) -> states s_1..s_H, fields (H, B, ...); ``uniform`` (H, B, G)."""
        states = []
        state = start
        for t in range(actions.shape[0]):
            state = self.img_step(state, actions[t], None if uniform is None else uniform[t])
            states.append(state)
        return RSSMState.stack(states)


class PackedRSSM:
    """``RSSM.img_step`` on packed weights, on raw (deter, stoch) rows (N, D), (N, G*K): the prior's
    logits are not kept. The categorical sample is taken in float32 whatever the packing dtype."""

    def __init__(self, rssm: RSSM, dtype: torch.dtype) -> None:
        self.config, self.dtype = rssm.config, dtype
        self.input_layer = PackedMLP(rssm.input_layer, dtype)
        self.cell = rssm.cell.packed(dtype)
        self.prior_head = PackedMLP(rssm.prior_head, dtype)

    def img_step(self, deter: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor,
                 uniform: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """p(s_{t+1} | s_t, a_t) with the given uniforms (N, G): (deter, stoch) -> (deter', stoch')."""
        deter = self.cell(self.input_layer(torch.cat([stoch, action], -1)), deter)
        return deter, self._sample(self.prior_head(deter), uniform)

    def _sample(self, raw: torch.Tensor, uniform: torch.Tensor) -> torch.Tensor:
        """``RSSM._stochastic``'s one-hot sample (N, G*K), by inverting each group's CDF with ``uniform``."""
        config = self.config
        probs = short_softmax(raw.float().unflatten(-1, (config.stoch_groups, config.stoch_classes)))
        if config.unimix > 0.0:
            probs = (1.0 - config.unimix) * probs + config.unimix / config.stoch_classes
        # RSSM._stochastic's index, (cdf < u).sum() clamped to the last class, written as a one-hot step:
        # the CDF is monotone, so [cdf_k >= u] turns on at the sampled class and stays on (forcing
        # cdf_K = 1 does the clamp). Elementwise, so a compiled rollout vectorises it.
        cdf = probs.cumsum(-1)
        cdf[..., -1] = 1.0
        reached = (cdf >= uniform.unsqueeze(-1)).to(self.dtype)
        return (reached - F.pad(reached[..., :-1], (1, 0))).flatten(-2)


def short_softmax(logits: torch.Tensor) -> torch.Tensor:
    """Softmax over a short last axis. ``Tensor.softmax(-1)`` is about 6x slower on CPU when that axis
    holds only a few classes (it vectorises along it), and this runs at every imagined step."""
    exponentials = (logits - logits.amax(-1, keepdim=True)).exp()
    return exponentials / exponentials.sum(-1, keepdim=True)


def short_log_softmax(logits: torch.Tensor) -> torch.Tensor:
    shifted = logits - logits.amax(-1, keepdim=True)
    return shifted - shifted.exp().sum(-1, keepdim=True).log()


def categorical_kl(lhs_logits: torch.Tensor, rhs_logits: torch.Tensor) -> torch.Tensor:
    """KL(lhs || rhs) of group categoricals (..., G, K), summed over groups -> (...)."""
    lhs_log = short_log_softmax(lhs_logits)
    return (lhs_log.exp() * (lhs_log - short_log_softmax(rhs_logits))).sum((-1, -2))
