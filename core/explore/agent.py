"""The networks of one run (world model, ensembles, AWR policy) and their training step."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from core.explore.methods import get_method
from core.explore.presets import ExploreConfig
from core.models.awr import AWRPolicy, change_rewards
from core.models.ensembles import ChangeEnsemble, LatentEnsemble
from core.models.world_model import WorldModel, batch_to_tensors
from core.types import Trajectory


class ExplorationAgent:
    """Everything a method learns: the world model always, plus the networks its method needs.

    Two copies exist during a run: the trainer's (``train_step``, ``update_policy``) and the
    sampler's (acting through ``core.explore.actors.method_actor``), which loads the trainer's
    published ``weights()`` between trajectories.
    """

    def __init__(self, config: ExploreConfig, device: torch.device) -> None:
        self.config = config
        self.method = get_method(config.method)
        self.device = device
        self.world_model = WorldModel(config.world_model, device)
        self.networks: dict[str, torch.nn.Module] = {"world_model": self.world_model}
        if self.method.trains_change_ensemble:
            self.networks["change_ensemble"] = ChangeEnsemble(config.ensemble, config.world_model, device)
        if self.method.trains_latent_ensemble:
            self.networks["latent_ensemble"] = LatentEnsemble(config.ensemble, config.world_model, device)
        if self.method.trains_policy:
            self.networks["policy"] = AWRPolicy(
                config.awr, config.world_model.feature_dim, config.world_model.action_dim, device
            )

    # Training (the trainer's copy).

    def train_step(self, batch: dict[str, np.ndarray]) -> dict[str, float]:
        """One update of the world model on a store batch, then of the ensembles on its posterior."""
        tensors = batch_to_tensors(batch, self.device)
        metrics, posterior = self.world_model.update(tensors)
        actions = tensors["actions"]
        if "change_ensemble" in self.networks:
            # p_psi is fit to the world model's own change predictions c_t = r_theta(s_t), as it is used in planning.
            with torch.no_grad():
                predicted_change = self.world_model.change(posterior, posterior[0])
            metrics.update(self.networks["change_ensemble"].update(predicted_change, posterior.stoch, actions))
        if "latent_ensemble" in self.networks:
            metrics.update(self.networks["latent_ensemble"].update(posterior.features(), posterior.stoch, actions))
        return metrics

    def update_policy(self, trajectories: Sequence[Trajectory]) -> dict[str, float]:
        """Refit the AWR policy on S_D, the top trajectories by summed change (Algorithm 1)."""
        batch = {
            "frames": np.stack([item.frames for item in trajectories], axis=1),
            "actions": np.stack([item.actions for item in trajectories], axis=1),
            "change": np.stack([item.change for item in trajectories], axis=1).astype(np.float32),
        }
        tensors = batch_to_tensors(batch, self.device)
        with torch.no_grad():
            features = self.world_model.features(self.world_model.observe(tensors["frames"], tensors["actions"]))
        return self.networks["policy"].update(features, tensors["actions"], change_rewards(tensors["change"]))

    # Weights and checkpoints.

    def weights(self) -> dict[str, dict[str, torch.Tensor]]:
        """A copy of every network's weights, safe to hand to another thread."""
        return {
            name: {key: value.detach().clone() for key, value in network.state_dict().items()}
            for name, network in self.networks.items()
        }

    def load_weights(self, weights: dict[str, dict[str, torch.Tensor]]) -> None:
        assert set(weights) == set(self.networks), (sorted(weights), sorted(self.networks))
        for name, network in self.networks.items():
            network.load_state_dict(weights[name])

    def training_state(self) -> dict[str, Any]:
        """Weights and optimiser states of every network."""
        return {name: network.training_state() for name, network in self.networks.items()}

    def load_training_state(self, state: dict[str, Any]) -> None:
        assert set(state) == set(self.networks), (sorted(state), sorted(self.networks))
        for name, network in self.networks.items():
            network.load_training_state(state[name])
