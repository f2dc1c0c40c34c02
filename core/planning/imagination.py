"""Batched imagined rollouts for CEM: the world model and ensembles' weights packed for scoring candidates.

CEM scores 512 candidates x 10 steps x 4 iterations per executed action, so the per-step arithmetic is
written out here against packed copies of the networks' weights instead of going through the modules:

- every linear layer is one GEMM on contiguous (N, in) rows, the change image is pooled by a GEMM
  with a block-averaging matrix (the pooled cells feed both objectives), and the ensemble members'
  first layers share one GEMM;
- the weights can be packed in bfloat16, whose GEMMs are 4-7x faster on CPUs with AMX and on GPUs;
  the categorical sample, the ensemble variance and the sums over the horizon stay in float32;
- the rollout can be compiled with ``torch.compile``, which fuses the elementwise chains (GRU gates,
  layer norms, the categorical sample) that dominate once the GEMMs are cheap.

The computation is the modules' own (``WorldModel.imagine``, ``WorldModel.change``,
``ChangeEnsemble.pooled_disagreement``, ``LatentEnsemble.disagreement``); tests hold the float32
packing to them. The packing is a snapshot: ``refresh`` re-packs after the networks' weights change.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from core.models.ensembles import ChangeEnsemble, LatentEnsemble
from core.models.networks import EnsembleMLP
from core.models.rssm import RSSMState
from core.models.world_model import WorldModel

# The rollout's terms, each summed over the horizon: environment change (Eq. max_ec), change-space
# disagreement (Eq. disag_rew) and latent disagreement (Plan2Explore, for LEXA).
TERMS = ("change", "change_disagreement", "latent_disagreement")


def can_compile(device: torch.device | str = "cpu") -> bool:
    """Whether ``torch.compile`` can build the rollout here: on CPU, inductor needs a C++ compiler."""
    if torch.device(device).type != "cpu":
        return True
    import shutil

    import torch._inductor.config as inductor

    compilers = [name for name in inductor.cpp.cxx if name] or ["g++"]
    return any(shutil.which(name) for name in compilers)


def fast_bfloat16() -> bool:
    """Whether bfloat16 GEMMs are fast here: CUDA, or a CPU with AMX or AVX512-BF16."""
    if torch.cuda.is_available():
        return True
    cpu = getattr(torch, "cpu", None)
    checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
    return any(getattr(cpu, name, lambda: False)() for name in checks)


@dataclass
class _Linear:
    weight: torch.Tensor  # (in, out), contiguous: x @ weight
    bias: torch.Tensor | None

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return x @ self.weight if self.bias is None else torch.addmm(self.bias, x, self.weight)


@dataclass
class _Norm:
    weight: torch.Tensor
    bias: torch.Tensor
    eps: float

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return F.layer_norm(x, self.weight.shape, self.weight, self.bias, self.eps)


def _copy(tensor: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """A packed copy, never a view of the live weights: a snapshot changes only on ``refresh``."""
    return tensor.detach().to(dtype, copy=True).contiguous()


def _pack_linear(layer: torch.nn.Linear, dtype: torch.dtype) -> _Linear:
    bias = None if layer.bias is None else _copy(layer.bias, dtype)
    return _Linear(_copy(layer.weight.t(), dtype), bias)


def _pack_norm(layer: torch.nn.LayerNorm, dtype: torch.dtype) -> _Norm:
    return _Norm(_copy(layer.weight, dtype), _copy(layer.bias, dtype), layer.eps)


class _PackedEnsemble:
    """An ``EnsembleMLP``'s members: first layers as one (in, K*h) GEMM, the rest as batched GEMMs."""

    def __init__(self, members: EnsembleMLP, dtype: torch.dtype) -> None:
        first = members.hidden[0]
        count, in_dim, out_dim = first.weight.shape
        self.count, self.width = count, out_dim
        self.first = _Linear(_copy(first.weight.permute(1, 0, 2).reshape(in_dim, count * out_dim), dtype),
                             _copy(first.bias.reshape(count * out_dim), dtype))
        self.layers = [(_copy(layer.weight, dtype), _copy(layer.bias, dtype))
                       for layer in [*members.hidden[1:], members.out]]

    def variance(self, inputs: torch.Tensor) -> torch.Tensor:
        """Unbiased variance across members, averaged over outputs: (N, in) -> (N,) float32."""
        hidden = F.silu(self.first(inputs)).view(-1, self.count, self.width).transpose(0, 1)
        for index, (weight, bias) in enumerate(self.layers):
            hidden = torch.baddbmm(bias, hidden, weight)
            if index < len(self.layers) - 1:
                hidden = F.silu(hidden)
        predictions = hidden.float()
        deviations = predictions - predictions.mean(0, keepdim=True)
        return deviations.square().sum(0).mean(-1) / (self.count - 1)


class Imagination:
    """Imagined rollouts of many candidate action sequences from one state, with the objectives' terms."""

    def __init__(self, world_model: WorldModel, change_ensemble: ChangeEnsemble | None = None,
                 latent_ensemble: LatentEnsemble | None = None, bfloat16: bool = False,
                 compile: bool = False) -> None:
        self.world_model = world_model
        self.change_ensemble = change_ensemble
        self.latent_ensemble = latent_ensemble
        self.dtype = torch.bfloat16 if bfloat16 else torch.float32
        self.device = world_model.device
        if compile and not can_compile(self.device):
            raise RuntimeError("CEMConfig.compile needs a C++ compiler for torch.compile on CPU (g++ was not found); "
                               "install one or plan without compiling")
        self.compiled = compile
        self.refresh()

    @torch.no_grad()
    def refresh(self) -> None:
        """Re-pack the networks' current weights."""
        model, dtype = self.world_model, self.dtype
        config = model.config
        rssm = model.rssm
        self.input_layer = (_pack_linear(rssm.input_layer[0], dtype), _pack_norm(rssm.input_layer[1], dtype))
        self.gru = (_pack_linear(rssm.cell.linear, dtype), _pack_norm(rssm.cell.norm, dtype))
        self.prior = (_pack_linear(rssm.prior_head[0], dtype), _pack_norm(rssm.prior_head[1], dtype),
                      _pack_linear(rssm.prior_head[3], dtype))
        head = model.change_head
        self.change_head = (_pack_linear(head[0], dtype), _pack_norm(head[1], dtype), _pack_linear(head[3], dtype),
                            _pack_norm(head[4], dtype), _pack_linear(head[6], dtype))
        assert len(head) == 7, "the change head is mlp(layers=2)"
        self.groups, self.classes, self.unimix = config.stoch_groups, config.stoch_classes, config.unimix
        size = config.change_size
        pooled = self.change_ensemble.config.pooled_size if self.change_ensemble is not None else size // 4
        block = size // pooled
        cells = torch.arange(size, device=self.device) // block
        cell_index = (cells[:, None] * pooled + cells[None, :]).reshape(-1)
        # (C*C, P*P): each pixel's change probability averaged into its block's cell.
        self.pool = (F.one_hot(cell_index, pooled * pooled).to(torch.float32) / block**2).to(dtype)
        self.change_members = (None if self.change_ensemble is None
                               else _PackedEnsemble(self.change_ensemble.members, dtype))
        self.latent_members = (None if self.latent_ensemble is None
                               else _PackedEnsemble(self.latent_ensemble.members, dtype))

    def terms(self, start: RSSMState, actions: torch.Tensor, terms: tuple[str, ...],
              uniform: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Roll candidates actions (H, N, A) out from ``start`` (1,) -> the requested terms, each (N,).

        ``uniform`` (H, N, G) in [0, 1) fixes the categorical samples (tests); by default they are drawn.
        """
        unknown = set(terms) - set(TERMS)
        assert not unknown and terms, (terms, TERMS)
        assert start.shape == (1,), f"plan from one state, got {tuple(start.shape)}"
        horizon, count, action_dim = actions.shape
        assert action_dim == self.world_model.config.action_dim, actions.shape
        if "change_disagreement" in terms:
            assert self.change_members is not None, "change disagreement needs the change ensemble"
        if "latent_disagreement" in terms:
            assert self.latent_members is not None, "latent disagreement needs the latent ensemble"
        if uniform is None:
            uniform = torch.rand(horizon, count, self.groups, device=self.device)
        assert uniform.shape == (horizon, count, self.groups), (uniform.shape, actions.shape)
        start = start.to(self.device)
        with torch.no_grad():
            first_pooled = self._pooled_change(start.deter.to(self.dtype), start.stoch.to(self.dtype))
            rollout = _compiled_rollout() if self.compiled else _rollout
            values = rollout(self, start.deter.to(self.dtype), start.stoch.to(self.dtype), first_pooled,
                             actions.to(self.device, self.dtype), uniform.to(self.device), tuple(terms))
        return dict(zip(terms, values, strict=True))

    # The arithmetic, one imagined step at a time (512 x 1024 change images stay in cache).

    def _pooled_change(self, deter: torch.Tensor, stoch: torch.Tensor) -> torch.Tensor:
        """r_theta(c | s) pooled to the ensemble's cells, (N, P*P); their mean is the changed fraction."""
        first, first_norm, second, second_norm, out = self.change_head
        hidden = F.silu(first_norm(first(torch.cat([deter, stoch], -1))))
        hidden = F.silu(second_norm(second(hidden)))
        return torch.sigmoid(out(hidden)) @ self.pool

    def _sample(self, deter: torch.Tensor, uniform: torch.Tensor) -> torch.Tensor:
        """The prior's one-hot sample given s's deterministic state, by inverting each group's CDF
        (as ``RSSM._stochastic`` does) with the given uniforms (N, G) -> (N, G*K)."""
        hidden_layer, norm, out = self.prior
        logits = out(F.silu(norm(hidden_layer(deter)))).float().unflatten(-1, (self.groups, self.classes))
        exponentials = (logits - logits.amax(-1, keepdim=True)).exp()
        probs = exponentials / exponentials.sum(-1, keepdim=True)
        if self.unimix > 0.0:
            probs = (1.0 - self.unimix) * probs + self.unimix / self.classes
        # RSSM._stochastic's index, (cdf < u).sum() clamped to the last class, written as a one-hot step:
        # the CDF is monotone, so [cdf_k >= u] turns on at the sampled class and stays on (forcing
        # cdf_K = 1 does the clamp). Elementwise, so a compiled rollout vectorises it.
        cdf = probs.cumsum(-1)
        cdf[..., -1] = 1.0
        reached = (cdf >= uniform.unsqueeze(-1)).to(self.dtype)
        return (reached - F.pad(reached[..., :-1], (1, 0))).flatten(-2)

    def _step(self, deter: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor,
              uniform: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The prior step p(s_{t+1} | s_t, a_t) of ``RSSM.img_step``: (deter, stoch) -> (deter', stoch')."""
        linear, norm = self.input_layer
        inputs = F.silu(norm(linear(torch.cat([stoch, action], -1))))
        linear, norm = self.gru
        reset, candidate, update = norm(linear(torch.cat([inputs, deter], -1))).chunk(3, -1)
        candidate = torch.tanh(torch.sigmoid(reset) * candidate)
        update = torch.sigmoid(update - 1.0)
        deter = update * candidate + (1.0 - update) * deter
        return deter, self._sample(deter, uniform)


def _rollout(self: Imagination, deter: torch.Tensor, stoch: torch.Tensor, first_pooled: torch.Tensor,
             actions: torch.Tensor, uniform: torch.Tensor, terms: tuple[str, ...]) -> list[torch.Tensor]:
    horizon, count, _ = actions.shape
    deter, stoch = deter.expand(count, -1), stoch.expand(count, -1)
    pooled = first_pooled.expand(count, -1)
    sums = {name: torch.zeros(count, device=actions.device) for name in terms}
    want_change = "change" in terms or "change_disagreement" in terms
    for t in range(horizon):
        action = actions[t]
        if "latent_disagreement" in terms:
            sums["latent_disagreement"] += self.latent_members.variance(torch.cat([deter, stoch, action], -1))
        taken = (pooled, stoch, action)
        deter, stoch = self._step(deter, stoch, action, uniform[t])
        if want_change:
            if "change_disagreement" in terms:
                # Eq. (disag_rew): Var_k p_psi(c_{t+1} | c_t, s_t, a_t), on the step just taken.
                sums["change_disagreement"] += self.change_members.variance(torch.cat(taken, -1))
            pooled = self._pooled_change(deter, stoch)
            if "change" in terms:
                sums["change"] += pooled.float().mean(-1)
    return [sums[name] for name in terms]


_COMPILED = None


def _compiled_rollout():
    """``_rollout`` under ``torch.compile``, shared by every ``Imagination`` (the packed weights are inputs, so
    new weights reuse the compiled code; a new candidate count or horizon compiles once more)."""
    global _COMPILED
    if _COMPILED is None:
        _COMPILED = torch.compile(_rollout, dynamic=False)
    return _COMPILED
