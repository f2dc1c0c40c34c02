"""Exploration objectives as CEM score functions: environment change, change and latent disagreement."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from core.models.ensembles import ChangeEnsemble, LatentEnsemble
from core.models.rssm import RSSMState
from core.models.world_model import WorldModel
from core.planning.cem import CEMConfig
from core.planning.imagination import Imagination, fast_bfloat16


@dataclass(frozen=True)
class ObjectiveWeights:
    """How the terms add up. Environment change is the fraction of changed pixels per step (0..1);
    disagreements are variances (0..0.25 for change cells), hence the larger default weight."""

    change: float = 1.0
    change_disagreement: float = 10.0
    latent_disagreement: float = 1.0
    normalize: bool = False


@dataclass(frozen=True)
class Precision:
    """How the planner's imagined rollouts run (``core.planning.imagination``): bfloat16 GEMMs (fast on
    CPUs with AMX or AVX512-BF16 and on GPUs, slower elsewhere) and ``torch.compile`` (fuses the
    elementwise work; needs a C++ compiler on CPU, and compiles for up to a minute on first use)."""

    bfloat16: bool = False
    compile: bool = False
    shared_noise: bool = False

    @classmethod
    def of(cls, config: CEMConfig) -> Precision:
        """A planner config's choice; its ``bfloat16=None`` means wherever bfloat16 GEMMs are fast."""
        return cls(bfloat16=fast_bfloat16() if config.bfloat16 is None else config.bfloat16, compile=config.compile,
                   shared_noise=config.shared_noise)


def _imagination(world_model: WorldModel, change_ensemble: ChangeEnsemble | None = None,
                 latent_ensemble: LatentEnsemble | None = None, precision: Precision | None = None) -> Imagination:
    precision = precision or Precision()
    return Imagination(world_model, change_ensemble, latent_ensemble, bfloat16=precision.bfloat16,
                       compile=precision.compile, shared_noise=precision.shared_noise)


class Objective:
    """A CEM score function: one imagined rollout per call, its terms weighted and added.

    With ``normalize`` each term is first standardised across the candidates of the call (zero mean,
    unit spread), so the weights say how much each term counts in the ranking whatever its scale.
    ``last_terms`` keeps the raw terms of the latest call, for the planner's instrumentation.
    """

    def __init__(self, imagination: Imagination, start: RSSMState, weights: dict[str, float],
                 steps: int | None = None, normalize: bool = False, origin: RSSMState | None = None) -> None:
        self.imagination, self.start, self.weights = imagination, start, weights
        self.steps, self.normalize, self.origin = steps, normalize, origin
        self.last_terms: dict[str, torch.Tensor] = {}

    def __call__(self, actions: torch.Tensor) -> torch.Tensor:
        terms = self.imagination.terms(self.start, actions, tuple(self.weights), steps=self.steps, origin=self.origin)
        self.last_terms = terms
        total = torch.zeros(actions.shape[1], device=actions.device)
        for name, weight in self.weights.items():
            term = terms[name].float()
            if self.normalize:
                term = (term - term.mean()) / (term.std() + 1e-8)
            total = total + weight * term
        return total

    def spreads(self) -> dict[str, float]:
        """Each raw term's standard deviation across the latest call's candidates."""
        return {name: float(term.float().std()) for name, term in self.last_terms.items()}


def environment_change(world_model: WorldModel, start: RSSMState, precision: Precision | None = None,
                       steps: int | None = None, origin: RSSMState | None = None) -> Objective:
    """Eq. (max_ec): the sum over the imagined rollout of predicted change r_theta(c_{t+1} | s_{t+1}).
    ``origin``: the trajectory's s_0, for a change head that reads it (``WorldModelConfig.change_from_start``)."""
    return Objective(_imagination(world_model, precision=precision), start, {"change": 1.0}, steps, origin=origin)


def change_disagreement(world_model: WorldModel, ensemble: ChangeEnsemble, start: RSSMState,
                        precision: Precision | None = None, steps: int | None = None,
                        origin: RSSMState | None = None) -> Objective:
    """Eq. (disag_rew) alone: change-space ensemble variance along the imagined rollout."""
    return Objective(_imagination(world_model, ensemble, precision=precision), start,
                     {"change_disagreement": 1.0}, steps, origin=origin)


def alan(world_model: WorldModel, ensemble: ChangeEnsemble, start: RSSMState,
         weights: ObjectiveWeights = ObjectiveWeights(), precision: Precision | None = None,
         steps: int | None = None, origin: RSSMState | None = None) -> Objective:
    """ALAN: environment change plus change-space disagreement, from one shared rollout."""
    return Objective(_imagination(world_model, ensemble, precision=precision), start,
                     {"change": weights.change, "change_disagreement": weights.change_disagreement}, steps,
                     weights.normalize, origin)


def latent_disagreement(world_model: WorldModel, ensemble: LatentEnsemble, start: RSSMState,
                        weights: ObjectiveWeights = ObjectiveWeights(), precision: Precision | None = None,
                        steps: int | None = None) -> Objective:
    """LEXA's explorer objective (Plan2Explore): latent ensemble variance along the imagined rollout.

    LEXA itself trains an explorer actor-critic in imagination on this reward; here the same reward is
    maximised by CEM through the same world model as the other methods, so the comparison isolates
    the objective (latent vs change-space disagreement) rather than the optimiser.
    """
    return Objective(_imagination(world_model, latent_ensemble=ensemble, precision=precision), start,
                     {"latent_disagreement": weights.latent_disagreement}, steps)
