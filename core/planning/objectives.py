"""Exploration objectives as CEM score functions: environment change, change and latent disagreement."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from core.models.ensembles import ChangeEnsemble, LatentEnsemble
from core.models.rssm import RSSMState
from core.models.world_model import WorldModel
from core.planning.cem import ScoreFn


@dataclass(frozen=True)
class ObjectiveWeights:
    """How the terms add up. Environment change is the fraction of changed pixels per step (0..1);
    disagreements are variances (0..0.25 for change cells), hence the larger default weight."""

    change: float = 1.0
    change_disagreement: float = 10.0
    latent_disagreement: float = 1.0


def _start(world_model: WorldModel, start: RSSMState, count: int) -> RSSMState:
    assert start.shape == (1,), f"plan from one state, got {tuple(start.shape)}"
    return start.to(world_model.device).expand(count)


def _rollout(world_model: WorldModel, start: RSSMState, actions: torch.Tensor) -> tuple[RSSMState, RSSMState]:
    """(start repeated to N, imagined s_1..s_H) for candidates actions (H, N, A)."""
    assert actions.ndim == 3 and actions.shape[-1] == world_model.config.action_dim, actions.shape
    first = _start(world_model, start, actions.shape[1])
    return first, world_model.imagine(first, actions)


def _taken_stoch(first: RSSMState, states: RSSMState) -> torch.Tensor:
    """The latents s_0..s_{H-1} the actions are taken in, from s_0 (N,) and s_1..s_H (H, N) -> (H, N, S)."""
    assert states.shape[1:] == first.shape, (states.shape, first.shape)
    return torch.cat([first.stoch[None], states.stoch[:-1]])


def _per_step(function, states: RSSMState) -> torch.Tensor:
    """``function`` of each step's states (N,), stacked to (H, N, ...). One step at a time keeps the
    512 x 1024 change images in cache: about 40% cheaper than evaluating all H steps at once."""
    return torch.stack([function(states[step]) for step in range(states.shape[0])])


def _change_terms(world_model: WorldModel, ensemble: ChangeEnsemble, first: RSSMState, states: RSSMState,
                  actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(environment change, change disagreement), each summed over the horizon -> (N,), (N,).

    Each change image is pooled once: the mean of the pooled cells is the changed fraction
    (Eq. max_ec), and the pooled cells are the ensemble's c_t input (Eq. disag_rew).
    """
    pooled = _per_step(lambda state: ensemble.pool(world_model.change(state)), states)
    environment = pooled.mean(-1).sum(0)
    first_pooled = ensemble.pool(world_model.change(first[:1])).expand(first.shape[0], -1)
    change_taken = torch.cat([first_pooled[None], pooled[:-1]])
    disagreement = ensemble.pooled_disagreement(change_taken, _taken_stoch(first, states), actions).sum(0)
    return environment, disagreement


def environment_change(world_model: WorldModel, start: RSSMState) -> ScoreFn:
    """Eq. (max_ec): the sum over the imagined rollout of predicted change r_theta(c_{t+1} | s_{t+1})."""

    @torch.no_grad()
    def score(actions: torch.Tensor) -> torch.Tensor:
        _, states = _rollout(world_model, start, actions)
        return _per_step(lambda state: world_model.change(state).mean((-1, -2)), states).sum(0)

    return score


def change_disagreement(world_model: WorldModel, ensemble: ChangeEnsemble, start: RSSMState) -> ScoreFn:
    """Eq. (disag_rew) alone: change-space ensemble variance along the imagined rollout."""

    @torch.no_grad()
    def score(actions: torch.Tensor) -> torch.Tensor:
        first, states = _rollout(world_model, start, actions)
        return _change_terms(world_model, ensemble, first, states, actions)[1]

    return score


def alan(world_model: WorldModel, ensemble: ChangeEnsemble, start: RSSMState,
         weights: ObjectiveWeights = ObjectiveWeights()) -> ScoreFn:
    """ALAN: environment change plus change-space disagreement, from one shared rollout."""

    @torch.no_grad()
    def score(actions: torch.Tensor) -> torch.Tensor:
        first, states = _rollout(world_model, start, actions)
        environment, disagreement = _change_terms(world_model, ensemble, first, states, actions)
        return weights.change * environment + weights.change_disagreement * disagreement

    return score


def latent_disagreement(world_model: WorldModel, ensemble: LatentEnsemble, start: RSSMState,
                        weights: ObjectiveWeights = ObjectiveWeights()) -> ScoreFn:
    """LEXA's explorer objective (Plan2Explore): latent ensemble variance along the imagined rollout.

    LEXA itself trains an explorer actor-critic in imagination on this reward; here the same reward is
    maximised by CEM through the same world model as the other methods, so the comparison isolates
    the objective (latent vs change-space disagreement) rather than the optimiser.
    """

    @torch.no_grad()
    def score(actions: torch.Tensor) -> torch.Tensor:
        first, states = _rollout(world_model, start, actions)
        taken = RSSMState(torch.cat([first.deter[None], states.deter[:-1]]), _taken_stoch(first, states),
                          torch.cat([first.logits[None], states.logits[:-1]]))
        return weights.latent_disagreement * ensemble.disagreement(world_model.features(taken), actions).sum(0)

    return score
