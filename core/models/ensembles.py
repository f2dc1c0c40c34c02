"""Disagreement ensembles: change-space p_psi(c_{t+1} | c_t, s_t, a_t) (ALAN) and latent-space (LEXA)."""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from core.models.config import EnsembleConfig, WorldModelConfig
from core.models.networks import EnsembleMLP, PackedEnsembleMLP


def _member_variance(predictions: torch.Tensor) -> torch.Tensor:
    """Unbiased variance over the leading member axis; written out because ``Tensor.var(0)`` reduces
    a strided axis several times slower, and this runs on every CEM candidate."""
    deviations = predictions - predictions.mean(0, keepdim=True)
    return deviations.square().sum(0) / (predictions.shape[0] - 1)


class _Ensemble(nn.Module):
    """K vectorised MLP members trained by regression on the same data from different initialisations;
    the variance across their predictions is the exploration reward (Eq. disag_rew)."""

    def __init__(self, config: EnsembleConfig, in_dim: int, out_dim: int, device: torch.device | str):
        super().__init__()
        self.config = config
        self.members = EnsembleMLP(config.members, in_dim, config.hidden_dim, out_dim, config.layers)
        self.in_dim, self.out_dim = in_dim, out_dim
        self.device = torch.device(device)
        self.to(self.device)
        self.optimizer = torch.optim.Adam(self.parameters(), lr=config.learning_rate, eps=1e-5)

    def _predict(self, inputs: torch.Tensor) -> torch.Tensor:
        assert inputs.shape[-1] == self.in_dim, (inputs.shape, self.in_dim)
        return self.members(inputs)

    def _variance(self, inputs: torch.Tensor) -> torch.Tensor:
        """Variance across members, averaged over output dimensions: (...)."""
        return _member_variance(self._predict(inputs)).mean(-1)

    def _regression_step(self, inputs: torch.Tensor, targets: torch.Tensor, name: str) -> dict[str, float]:
        assert targets.shape == (*inputs.shape[:-1], self.out_dim), (targets.shape, inputs.shape)
        self.train()
        predictions = self._predict(inputs)
        loss = (predictions - targets.unsqueeze(0)).square().mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        grad_norm = nn.utils.clip_grad_norm_(self.parameters(), self.config.grad_clip)
        self.optimizer.step()
        with torch.no_grad():
            disagreement = _member_variance(predictions).mean()
        return {f"loss/{name}": loss.item(), f"loss/{name}_grad_norm": grad_norm.item(),
                f"explore/{name}_train_disagreement": disagreement.item()}

    def training_state(self) -> dict[str, Any]:
        return {"model": self.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_training_state(self, state: dict[str, Any]) -> None:
        self.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])


class ChangeEnsemble(_Ensemble):
    """ALAN's agent-centric module: K models of the next predicted change given the predicted change,
    the sampled latent and the action, p_psi(k)(c_{t+1} | c_t, s_t, a_t).

    Change images enter and leave average-pooled to ``pooled_size``² cells (see EnsembleConfig).
    Trained on the world model's own change predictions along posterior states.
    """

    def __init__(self, config: EnsembleConfig, model_config: WorldModelConfig, device: torch.device | str = "cpu"):
        assert model_config.change_size % config.pooled_size == 0, (model_config.change_size, config.pooled_size)
        cells = config.pooled_size**2
        super().__init__(config, cells + model_config.stoch_dim + model_config.action_dim, cells, device)

    def pool(self, change: torch.Tensor) -> torch.Tensor:
        """Change probabilities (..., C, C) -> pooled cells (..., P*P), the mean over each block."""
        lead, size = change.shape[:-2], change.shape[-1]
        pooled = F.avg_pool2d(change.reshape(-1, 1, size, size), size // self.config.pooled_size)
        return pooled.reshape(*lead, -1)

    def inputs(self, pooled: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """pooled change (..., P*P), stoch (..., S), action (..., A) -> member input (..., in)."""
        return torch.cat([pooled, stoch, action], -1)

    def predict(self, change: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Each member's pooled next change from change (..., C, C), (K, ..., P*P)."""
        return self._predict(self.inputs(self.pool(change), stoch, action))

    def disagreement(self, change: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Eq. (disag_rew): Var_k of the predicted next change given change (..., C, C), averaged over
        cells -> (...)."""
        return self.pooled_disagreement(self.pool(change), stoch, action)

    def pooled_disagreement(self, pooled: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``disagreement`` on already pooled change (..., P*P): the planner pools once for both terms."""
        return self._variance(self.inputs(pooled, stoch, action))

    def packed(self, dtype: torch.dtype = torch.float32) -> PackedChangeEnsemble:
        """A snapshot of the members for scoring CEM's candidates (see ``PackedChangeEnsemble``)."""
        return PackedChangeEnsemble(self.members.packed(dtype))

    def loss_inputs(self, change: torch.Tensor, stoch: torch.Tensor, actions: torch.Tensor
                    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Sequences change (L+1, B, C, C), stoch (L+1, B, S), actions (L, B, A) -> (inputs, targets)."""
        steps = actions.shape[0]
        assert change.shape[0] == stoch.shape[0] == steps + 1, (change.shape, stoch.shape, actions.shape)
        pooled = self.pool(change)
        return self.inputs(pooled[:-1], stoch[:-1], actions), pooled[1:]

    def loss(self, change: torch.Tensor, stoch: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Mean squared error of every member on the sequences (see ``loss_inputs``)."""
        inputs, targets = self.loss_inputs(change, stoch, actions)
        return (self._predict(inputs) - targets.unsqueeze(0)).square().mean()

    def update(self, change: torch.Tensor, stoch: torch.Tensor, actions: torch.Tensor) -> dict[str, float]:
        """One optimiser step on the world model's (detached) change predictions along posterior states."""
        inputs, targets = self.loss_inputs(change.detach(), stoch.detach(), actions)
        return self._regression_step(inputs, targets.detach(), "change_ensemble")


class LatentEnsemble(_Ensemble):
    """Plan2Explore's latent disagreement for the LEXA baseline: K models of the next stochastic state
    from the current features and action; the variance of their predictions is the reward."""

    def __init__(self, config: EnsembleConfig, model_config: WorldModelConfig, device: torch.device | str = "cpu"):
        super().__init__(config, model_config.feature_dim + model_config.action_dim, model_config.stoch_dim, device)

    def predict(self, features: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Each member's next stochastic state, (K, ..., S)."""
        return self._predict(torch.cat([features, action], -1))

    def disagreement(self, features: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Var_k of the predicted next latent, averaged over its dimensions -> (...)."""
        return self._variance(torch.cat([features, action], -1))

    def packed(self, dtype: torch.dtype = torch.float32) -> PackedLatentEnsemble:
        """A snapshot of the members for scoring CEM's candidates (see ``PackedLatentEnsemble``)."""
        return PackedLatentEnsemble(self.members.packed(dtype))

    def loss(self, features: torch.Tensor, stoch: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """features (L+1, B, F), stoch (L+1, B, S), actions (L, B, A): predict stoch[t+1] from features[t], a_t."""
        inputs = torch.cat([features[:-1], actions], -1)
        return (self._predict(inputs) - stoch[1:].unsqueeze(0)).square().mean()

    def update(self, features: torch.Tensor, stoch: torch.Tensor, actions: torch.Tensor) -> dict[str, float]:
        """One optimiser step on detached posterior features and next latents."""
        steps = actions.shape[0]
        assert features.shape[0] == stoch.shape[0] == steps + 1, (features.shape, stoch.shape, actions.shape)
        inputs = torch.cat([features[:-1].detach(), actions], -1)
        return self._regression_step(inputs, stoch[1:].detach(), "latent_ensemble")


class _PackedEnsemble:
    """An ensemble's members on packed weights (``EnsembleMLP.packed``); the variance is float32 whatever
    the packing dtype."""

    def __init__(self, members: PackedEnsembleMLP) -> None:
        self.members = members

    def _variance(self, inputs: torch.Tensor) -> torch.Tensor:
        """Unbiased variance across members, averaged over outputs: (N, in) -> (N,) float32."""
        predictions = self.members(inputs).float()
        deviations = predictions - predictions.mean(0, keepdim=True)
        return deviations.square().sum(0).mean(-1) / (self.members.count - 1)


class PackedChangeEnsemble(_PackedEnsemble):
    """``ChangeEnsemble.pooled_disagreement`` on packed weights, for CEM's candidates."""

    def disagreement(self, pooled: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Eq. (disag_rew) from pooled change (N, P*P), stoch (N, S) and action (N, A) -> (N,)."""
        return self._variance(torch.cat([pooled, stoch, action], -1))


class PackedLatentEnsemble(_PackedEnsemble):
    """``LatentEnsemble.disagreement`` on packed weights, for CEM's candidates."""

    def disagreement(self, deter: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Latent disagreement from the features [deter (N, D), stoch (N, S)] and action (N, A) -> (N,)."""
        return self._variance(torch.cat([deter, stoch, action], -1))
