"""Batched imagined rollouts for CEM: many candidate action sequences from one state, with the objectives' terms.

CEM scores 512 candidates x 10 steps x 4 iterations per executed action, so the rollout runs on the
networks' packed verbs (``WorldModel.packed``, ``ChangeEnsemble.packed``, ``LatentEnsemble.packed``):
snapshots of their weights with every linear layer one GEMM on contiguous (N, in) rows, the change
image pooled by one GEMM (the pooled cells feed both objectives), the ensemble members' first layers
sharing one GEMM. The rollout itself adds:

- bfloat16 packing, whose GEMMs are 4-7x faster on CPUs with AMX and on GPUs; the categorical sample,
  the ensemble variance and the sums over the horizon stay in float32;
- ``torch.compile``, which fuses the elementwise chains (GRU gates, layer norms, the categorical sample)
  that dominate once the GEMMs are cheap.

Tests hold the float32 rollout to the modules' eager verbs (``WorldModel.imagine``, ``WorldModel.change``,
``ChangeEnsemble.disagreement``, ``LatentEnsemble.disagreement``). The packing is a snapshot: ``refresh``
re-packs after the networks' weights change.
"""

from __future__ import annotations

import torch

from core.models.ensembles import ChangeEnsemble, LatentEnsemble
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


class Imagination:
    """Imagined rollouts of many candidate action sequences from one state, with the objectives' terms."""

    def __init__(self, world_model: WorldModel, change_ensemble: ChangeEnsemble | None = None,
                 latent_ensemble: LatentEnsemble | None = None, bfloat16: bool = False,
                 compile: bool = False, shared_noise: bool = False) -> None:
        self.world_model = world_model
        self.change_ensemble = change_ensemble
        self.latent_ensemble = latent_ensemble
        self.dtype = torch.bfloat16 if bfloat16 else torch.float32
        self.device = world_model.device
        if compile and not can_compile(self.device):
            raise RuntimeError("CEMConfig.compile needs a C++ compiler for torch.compile on CPU (g++ was not found); "
                               "install one or plan without compiling")
        self.compiled = compile
        self.shared_noise = shared_noise
        self.refresh()

    @torch.no_grad()
    def refresh(self) -> None:
        """Re-pack the networks' current weights."""
        size = self.world_model.config.change_size
        # Without the change ensemble only the pooled cells' mean is used, the changed fraction.
        pooled = self.change_ensemble.config.pooled_size if self.change_ensemble is not None else size // 4
        self.model = self.world_model.packed(self.dtype, pooled)
        self.change_members = None if self.change_ensemble is None else self.change_ensemble.packed(self.dtype)
        self.latent_members = None if self.latent_ensemble is None else self.latent_ensemble.packed(self.dtype)

    def terms(self, start: RSSMState, actions: torch.Tensor, terms: tuple[str, ...],
              uniform: torch.Tensor | None = None, steps: int | None = None,
              origin: RSSMState | None = None) -> dict[str, torch.Tensor]:
        """Roll candidates actions (H, N, A) out from ``start`` (1,) -> the requested terms, each (N,).

        ``uniform`` (H, N, G) in [0, 1) fixes the categorical samples (tests); by default they are drawn,
        one draw per candidate, or one shared by every candidate (``shared_noise``: candidates are then
        ranked on the same imagined future, not on their luck). ``steps`` counts only the first
        ``steps`` imagined steps (the trajectory ends there: change is measured against its first frame).
        ``origin`` (1,) is the trajectory's first posterior s_0, which a change head with
        ``WorldModelConfig.change_from_start`` reads beside each imagined state.
        """
        unknown = set(terms) - set(TERMS)
        assert not unknown and terms, (terms, TERMS)
        assert start.shape == (1,), f"plan from one state, got {tuple(start.shape)}"
        horizon, count, action_dim = actions.shape
        assert action_dim == self.world_model.config.action_dim, actions.shape
        groups = self.world_model.config.stoch_groups
        if "change_disagreement" in terms:
            assert self.change_members is not None, "change disagreement needs the change ensemble"
        if "latent_disagreement" in terms:
            assert self.latent_members is not None, "latent disagreement needs the latent ensemble"
        if uniform is None:
            draws = 1 if self.shared_noise else count
            uniform = torch.rand(horizon, draws, groups, device=self.device).expand(horizon, count, groups)
        assert uniform.shape == (horizon, count, groups), (uniform.shape, actions.shape)
        counted = torch.ones(horizon, device=self.device)
        if steps is not None:
            assert steps >= 1, steps
            counted[steps:] = 0.0
        start = start.to(self.device)
        want_change = "change" in terms or "change_disagreement" in terms
        with torch.no_grad():
            origin_bias = None
            if want_change and self.world_model.config.change_from_start:
                assert origin is not None and origin.shape == (1,), "this world model's change head reads the trajectory's s_0"
                origin_bias = self.model.origin_bias(origin.to(self.device).features().to(self.dtype))
            if want_change:
                first_pooled = self.model.pooled_change(start.deter.to(self.dtype), start.stoch.to(self.dtype),
                                                        origin_bias)
            else:  # latent disagreement alone never reads the pooled change
                first_pooled = torch.zeros(1, self.model.pool.shape[1], device=self.device, dtype=self.dtype)
            rollout = _compiled_rollout() if self.compiled else _rollout
            values = rollout(self, start.deter.to(self.dtype), start.stoch.to(self.dtype), first_pooled,
                             actions.to(self.device, self.dtype), uniform.to(self.device), counted, tuple(terms),
                             origin_bias)
        return dict(zip(terms, values, strict=True))


def _rollout(self: Imagination, deter: torch.Tensor, stoch: torch.Tensor, first_pooled: torch.Tensor,
             actions: torch.Tensor, uniform: torch.Tensor, counted: torch.Tensor,
             terms: tuple[str, ...], origin_bias: torch.Tensor | None = None) -> list[torch.Tensor]:
    horizon, count, _ = actions.shape
    deter, stoch = deter.expand(count, -1), stoch.expand(count, -1)
    pooled = first_pooled.expand(count, -1)
    sums = {name: torch.zeros(count, device=actions.device) for name in terms}
    want_change = "change" in terms or "change_disagreement" in terms
    for t in range(horizon):
        action = actions[t]
        if "latent_disagreement" in terms:
            sums["latent_disagreement"] += counted[t] * self.latent_members.disagreement(deter, stoch, action)
        taken = (pooled, stoch, action)
        deter, stoch = self.model.imagine_step(deter, stoch, action, uniform[t])
        if want_change:
            if "change_disagreement" in terms:
                # Eq. (disag_rew): Var_k p_psi(c_{t+1} | c_t, s_t, a_t), on the step just taken.
                sums["change_disagreement"] += counted[t] * self.change_members.disagreement(*taken)
            pooled = self.model.pooled_change(deter, stoch, origin_bias)
            if "change" in terms:
                sums["change"] += counted[t] * pooled.float().mean(-1)
    return [sums[name] for name in terms]


_COMPILED = None


def _compiled_rollout():
    """``_rollout`` under ``torch.compile``, shared by every ``Imagination`` (the packed weights are inputs, so
    new weights reuse the compiled code; a new candidate count or horizon compiles once more)."""
    global _COMPILED
    if _COMPILED is None:
        _COMPILED = torch.compile(_rollout, dynamic=False)
    return _COMPILED
