"""Batched cross-entropy method over action sequences, model-predictive with a shifted warm start."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

ScoreFn = Callable[[torch.Tensor], torch.Tensor]
"""Candidate action sequences (H, N, A) -> one score per candidate (N,); higher is better."""


@dataclass(frozen=True)
class CEMConfig:
    """Planner budget and sampling distribution; actions live in [action_low, action_high].

    ``bfloat16`` and ``compile`` say how the exploration objectives roll candidates out
    (``core.planning.imagination``): bfloat16 GEMMs are several times faster on CPUs with AMX or
    AVX512-BF16 and on GPUs and slower elsewhere, so ``None`` picks them where they are fast;
    ``compile`` fuses the rollout's elementwise work with ``torch.compile`` (a C++ compiler on CPU,
    up to a minute on first use). The CEM statistics are float32 either way.

    ``shared_noise``: the candidates of one scoring call are imagined with the same latent samples
    (common random numbers), so they are ranked on their actions rather than on their luck.
    ``execute``: "mean" returns the refitted mean as the plan (its first action is executed), "best"
    the single best candidate scored, "sample" a draw from the refitted distribution N(mean, std) (as
    TD-MPC2 acts while it trains: where the objective cannot tell candidates apart the std stays wide
    and the plan explores; where it can, the draw stays near the mean). Both defaults were chosen on the development seeds
    (docs/science.md, wave 2, section 3).
    """

    candidates: int = 512
    horizon: int = 10
    iterations: int = 4
    elites: int = 64
    init_std: float = 0.5
    min_std: float = 0.05
    max_std: float = 1.0
    momentum: float = 0.1
    action_low: float = -1.0
    action_high: float = 1.0
    bfloat16: bool | None = None
    compile: bool = False
    shared_noise: bool = True
    execute: str = "mean"

    def __post_init__(self) -> None:
        assert 1 <= self.elites <= self.candidates, (self.elites, self.candidates)
        assert self.horizon >= 1 and self.iterations >= 1, (self.horizon, self.iterations)
        assert 0.0 <= self.momentum < 1.0, self.momentum
        assert 0.0 < self.min_std <= self.max_std, (self.min_std, self.max_std)
        assert self.execute in ("best", "mean", "sample"), self.execute

    @property
    def evaluations(self) -> int:
        """Candidate sequences scored per plan (the budget random shooting is compared at)."""
        return self.candidates * self.iterations


@dataclass
class CEMResult:
    """The plan to execute (``actions[0]``; the refitted mean or the best sequence, ``CEMConfig.execute``),
    the final distribution, and the best sequence scored with its score."""

    actions: torch.Tensor
    mean: torch.Tensor
    std: torch.Tensor
    score: float
    best: torch.Tensor


def shift(mean: torch.Tensor, fill: float = 0.0) -> torch.Tensor:
    """Warm start for the next step: drop the executed first action, append ``fill`` at the end."""
    return torch.cat([mean[1:], torch.full_like(mean[:1], fill)], 0)


@torch.no_grad()
def plan(score_fn: ScoreFn, config: CEMConfig, mean: torch.Tensor, std: torch.Tensor | None = None,
         generator: torch.Generator | None = None, proposals: torch.Tensor | None = None) -> CEMResult:
    """Maximise ``score_fn`` over action sequences (H, A) starting from N(mean, std).

    ``mean`` is the warm start (the previous solution shifted, or the AWR policy's imagined actions);
    it is also scored itself as one of the first iteration's candidates, so a good proposal is kept,
    and so are ``proposals`` (H, P, A), further sequences worth scoring (the previous plan, shifted).
    """
    horizon, action_dim = mean.shape
    assert horizon == config.horizon, (mean.shape, config.horizon)
    std = torch.full_like(mean, config.init_std) if std is None else std.clamp(config.min_std, config.max_std)
    assert std.shape == mean.shape, (std.shape, mean.shape)
    mean = mean.clamp(config.action_low, config.action_high)
    best_actions, best_score = mean, -float("inf")

    for iteration in range(config.iterations):
        # Sample candidates (clipped to the action space); keep the incoming mean as candidate 0.
        noise = torch.randn(horizon, config.candidates, action_dim, generator=generator,
                            device=mean.device, dtype=mean.dtype)
        candidates = (mean.unsqueeze(1) + std.unsqueeze(1) * noise).clamp(config.action_low, config.action_high)
        if iteration == 0:
            candidates[:, 0] = mean
            if proposals is not None:
                assert proposals.shape[0] == horizon and proposals.shape[1] < config.candidates, proposals.shape
                candidates[:, 1:1 + proposals.shape[1]] = proposals.clamp(config.action_low, config.action_high)

        # Score
        scores = score_fn(candidates)
        assert scores.shape == (config.candidates,), (scores.shape, config.candidates)
        scores = torch.nan_to_num(scores.float(), nan=-float("inf"))

        # Refit to elites
        elite_scores, elite_index = scores.topk(config.elites)
        elites = candidates[:, elite_index]
        if elite_scores[0] > best_score:
            best_score, best_actions = float(elite_scores[0]), elites[:, 0]
        elite_std = elites.std(1, unbiased=False) if config.elites > 1 else torch.zeros_like(std)
        mean = config.momentum * mean + (1.0 - config.momentum) * elites.mean(1)
        std = (config.momentum * std + (1.0 - config.momentum) * elite_std).clamp(config.min_std, config.max_std)

    # Select action: the best sequence scored, or the refitted mean; its first action is executed, then we replan.
    if config.execute == "best":
        chosen = best_actions
    elif config.execute == "mean":
        chosen = mean
    else:  # a draw from the refitted distribution: near the mean where the elites agree, wide where they do not
        noise = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
        chosen = (mean + std * noise).clamp(config.action_low, config.action_high)
    return CEMResult(actions=chosen.clone(), mean=mean, std=std, score=best_score, best=best_actions.clone())


@torch.no_grad()
def random_shooting(score_fn: ScoreFn, horizon: int, action_dim: int, evaluations: int, batch: int = 512,
                    low: float = -1.0, high: float = 1.0, generator: torch.Generator | None = None,
                    device: torch.device | str = "cpu") -> CEMResult:
    """The baseline: the best of ``evaluations`` uniform random sequences, scored ``batch`` at a time."""
    best_actions, best_score = None, -float("inf")
    for start in range(0, evaluations, batch):
        count = min(batch, evaluations - start)
        candidates = low + (high - low) * torch.rand(horizon, count, action_dim, generator=generator, device=device)
        scores = score_fn(candidates)
        index = int(scores.argmax())
        if float(scores[index]) > best_score:
            best_score, best_actions = float(scores[index]), candidates[:, index]
    assert best_actions is not None, evaluations
    mean = torch.full((horizon, action_dim), (low + high) / 2, device=device)
    return CEMResult(actions=best_actions.clone(), mean=mean, std=torch.full_like(mean, (high - low) / 12**0.5),
                     score=best_score, best=best_actions.clone())
