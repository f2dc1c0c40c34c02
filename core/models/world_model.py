"""The ALAN world model: RSSM, image encoder and decoder, embed decoder and the change head r_theta."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from core.models.config import WorldModelConfig
from core.models.networks import ImageDecoder, ImageEncoder, PackedLinear, PackedMLP, image_to_input, mlp
from core.models.rssm import RSSM, PackedRSSM, RSSMState, categorical_kl, short_log_softmax


def batch_to_tensors(batch: dict[str, np.ndarray], device: torch.device) -> dict[str, torch.Tensor]:
    """A ``ReplaySource.sample`` batch (time-major NumPy) -> tensors on ``device``; frames stay uint8."""
    tensors = {}
    for key, value in batch.items():
        tensor = torch.from_numpy(np.ascontiguousarray(value))
        tensors[key] = tensor if tensor.dtype == torch.uint8 else tensor.float()
    return {key: tensor.to(device, non_blocking=True) for key, tensor in tensors.items()}


class WorldModel(nn.Module):
    """RSSM world model of the paper (§World Model, §Environment Change) with a verb API.

    The planner uses only ``initial``, ``observe``, ``obs_step``, ``imagine``, ``imagine_step``,
    ``change``, ``features`` and ``packed`` (the same prior step and change head on a snapshot of the
    weights, for scoring many candidates); the trainer uses ``loss`` / ``update``. Layout is time-major:
    frames (L+1, B, H, W, 3) uint8, actions (L, B, A) with actions[t] leading from x_t to x_{t+1},
    change (L+1, B, C, C) in {0, 1}.
    """

    def __init__(self, config: WorldModelConfig, device: torch.device | str = "cpu"):
        super().__init__()
        self.config = config
        self.encoder = ImageEncoder(config.obs_size, config.conv_depth, config.embed_dim, config.stem)
        self.rssm = RSSM(config)
        self.decoder = ImageDecoder(config.feature_dim, config.decode_size, config.conv_depth)
        self.embed_decoder = mlp(config.feature_dim, config.hidden_dim, config.embed_dim, layers=1)
        change_inputs = config.feature_dim * (2 if config.change_from_start else 1)
        self.change_head = mlp(change_inputs, config.change_hidden, config.change_size**2, layers=2)
        # Change images are sparse: start the head at a few percent per pixel, not at 50%.
        nn.init.constant_(self.change_head[-1].bias, config.change_prior_logit)
        self.device = torch.device(device)
        self.to(self.device, memory_format=torch.channels_last)
        self.optimizer = torch.optim.Adam(self.parameters(), lr=config.learning_rate, eps=1e-5)

    # Verbs used by the planner and the sampler.

    def initial(self, batch: int) -> RSSMState:
        """The state before the first frame of a trajectory, batch (B,)."""
        return self.rssm.initial(batch, self.device)

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        """uint8 frames (..., H, W, 3) -> embeddings h (..., E)."""
        lead = frames.shape[:-3]
        embeds = self.encoder(image_to_input(frames.reshape(-1, *frames.shape[-3:]), self.config.obs_size))
        return embeds.reshape(*lead, self.config.embed_dim)

    def observe(self, frames: torch.Tensor, actions: torch.Tensor) -> RSSMState:
        """Posterior states for frames (L+1, B, H, W, 3) and actions (L, B, A) -> fields (L+1, B, ...)."""
        return self._filter(frames, actions)[0]

    def obs_step(self, state: RSSMState, action: torch.Tensor, frame: torch.Tensor) -> RSSMState:
        """One online filtering step: s_t (B,), a_t (B, A), x_{t+1} (B, H, W, 3) -> s_{t+1} (B,)."""
        return self.rssm.posterior(self.rssm.img_step(state, action), self.encode(frame))

    def imagine_step(self, state: RSSMState, action: torch.Tensor) -> RSSMState:
        """One prior step: s_t (B,), a_t (B, A) -> s_{t+1} (B,)."""
        return self.rssm.img_step(state, action)

    def imagine(self, start: RSSMState, actions: torch.Tensor, uniform: torch.Tensor | None = None) -> RSSMState:
        """Prior rollout from start (B,) under actions (H, B, A) -> s_1..s_H, fields (H, B, ...).
        ``uniform`` (H, B, groups) fixes the latent samples (see ``RSSM._stochastic``)."""
        assert actions.ndim == 3 and actions.shape[1:] == (*start.shape, self.config.action_dim), (
            actions.shape, start.shape)
        return self.rssm.rollout(start, actions, uniform)

    def features(self, state: RSSMState) -> torch.Tensor:
        """The policy and ensemble input [deter, stoch], (..., F)."""
        return state.features()

    def change_logits(self, state: RSSMState, start: RSSMState | None = None) -> torch.Tensor:
        size = self.config.change_size
        return self.change_head(self._change_input(state, start)).unflatten(-1, (size, size))

    def change(self, state: RSSMState, start: RSSMState | None = None) -> torch.Tensor:
        """r_theta(c_t | s_t): per-pixel change probabilities (..., C, C). With ``change_from_start`` the
        head also reads ``start``, the trajectory's first posterior s_0 (shape (B,) or one state (1,)
        broadcast over ``state``'s leading dimensions); without it ``start`` is ignored."""
        return torch.sigmoid(self.change_logits(state, start))

    def _change_input(self, state: RSSMState, start: RSSMState | None) -> torch.Tensor:
        features = state.features()
        if not self.config.change_from_start:
            return features
        assert start is not None, "this world model's change head reads the trajectory's first state s_0"
        origin = start.features()
        assert origin.shape[-1] == features.shape[-1] and origin.ndim <= features.ndim, (origin.shape, features.shape)
        return torch.cat([features, origin.expand_as(features)], -1)

    def packed(self, dtype: torch.dtype, pooled_size: int) -> PackedWorldModel:
        """A snapshot of the prior and the change head in ``dtype``, the change pooled to ``pooled_size``²
        cells (see ``PackedWorldModel``)."""
        return PackedWorldModel(self, dtype, pooled_size)

    def decode(self, state: RSSMState) -> torch.Tensor:
        """Mean reconstruction at decode_size, (..., 3, S, S) in [-0.5, 0.5] units."""
        lead = state.shape
        images = self.decoder(state.features().reshape(-1, self.config.feature_dim))
        return images.reshape(*lead, *images.shape[1:])

    # Training.

    def _filter(self, frames: torch.Tensor, actions: torch.Tensor) -> tuple[RSSMState, RSSMState, torch.Tensor]:
        """Posterior and prior states for every frame (x_0 follows a zero action from the initial state)."""
        steps, batch = actions.shape[:2]
        assert frames.shape[:2] == (steps + 1, batch) and frames.shape[-1] == 3, (frames.shape, actions.shape)
        assert actions.shape[-1] == self.config.action_dim, actions.shape
        embeds = self.encode(frames)
        actions = torch.cat([torch.zeros_like(actions[:1]), actions], 0)
        posterior, prior = self.rssm.filter(self.initial(batch), actions, embeds)
        return posterior, prior, embeds

    def _loss_and_states(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, float], RSSMState]:
        config = self.config
        frames, actions, change = batch["frames"], batch["actions"], batch["change"]
        assert change.shape == (frames.shape[0], frames.shape[1], config.change_size, config.change_size), (
            change.shape, frames.shape)
        posterior, prior, embeds = self._filter(frames, actions)
        features = posterior.features()
        flat = features.reshape(-1, config.feature_dim)

        # Image likelihood: unit-variance Gaussian at decode_size, summed over pixels.
        target = image_to_input(frames.reshape(-1, *frames.shape[-3:]), config.decode_size)
        image_loss = (self.decoder(flat) - target).square().sum((1, 2, 3)).mean()
        # Embed decoder g(e_t | s_t) against the (stopped) encoder embedding.
        embed_loss = (self.embed_decoder(features) - embeds.detach()).square().sum(-1).mean()
        # Change head r_theta(c_t | s_t[, s_0]): Bernoulli likelihood of the binary change image. With
        # ``change_from_start`` the batches are whole trajectories (``ExploreConfig`` checks that
        # batch_length is the episode length), so posterior[0] is s_0.
        change_logits = self.change_logits(posterior, posterior[0])
        change_loss = F.binary_cross_entropy_with_logits(change_logits, change, reduction="none").sum((-1, -2)).mean()
        # KL balancing (DreamerV2) with free nats applied to each side's batch mean.
        kl_prior = categorical_kl(posterior.logits.detach(), prior.logits).mean()
        kl_posterior = categorical_kl(posterior.logits, prior.logits.detach()).mean()
        kl_loss = (config.kl_balance * kl_prior.clamp(min=config.free_nats)
                   + (1.0 - config.kl_balance) * kl_posterior.clamp(min=config.free_nats))

        total = (config.image_scale * image_loss + config.embed_scale * embed_loss
                 + config.change_scale * change_loss + config.kl_scale * kl_loss)
        with torch.no_grad():
            accuracy = ((change_logits > 0) == (change > 0.5)).float().mean()
            metrics = {
                "loss/world_model": total.item(), "loss/image": image_loss.item(), "loss/embed": embed_loss.item(),
                "loss/change": change_loss.item(), "loss/kl": kl_prior.item(), "loss/change_accuracy": accuracy.item(),
                "loss/prior_entropy": _entropy(prior.logits).item(),
                "loss/posterior_entropy": _entropy(posterior.logits).item(),
            }
        return total, metrics, posterior

    def loss(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, float]]:
        """The ELBO terms on a time-major batch (see ``batch_to_tensors``) -> (total, named floats)."""
        total, metrics, _ = self._loss_and_states(batch)
        return total, metrics

    def update(self, batch: dict[str, torch.Tensor]) -> tuple[dict[str, float], RSSMState]:
        """One optimiser step on the batch -> (metrics, detached posterior states (L+1, B, ...)) so the
        ensembles and the policy can train on the same pass."""
        self.train()
        total, metrics, posterior = self._loss_and_states(batch)
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        metrics["loss/world_model_grad_norm"] = float(nn.utils.clip_grad_norm_(self.parameters(),
                                                                                self.config.grad_clip))
        self.optimizer.step()
        return metrics, posterior.detach()

    def training_state(self) -> dict[str, Any]:
        """Weights and optimiser state, for checkpoints."""
        return {"model": self.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_training_state(self, state: dict[str, Any]) -> None:
        self.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])


class PackedWorldModel:
    """``WorldModel.imagine_step`` and the change head r_theta pooled to cells, on packed weights and raw
    (deter, stoch) rows, for CEM's candidates (``core.planning.imagination`` rolls them out). bfloat16
    packing makes the GEMMs several times faster where bfloat16 is fast; the sample stays float32."""

    def __init__(self, model: WorldModel, dtype: torch.dtype, pooled_size: int) -> None:
        config = model.config
        assert config.change_size % pooled_size == 0, (config.change_size, pooled_size)
        self.config, self.dtype = config, dtype
        self.rssm: PackedRSSM = model.rssm.packed(dtype)
        self.change_head = PackedMLP(model.change_head, dtype)
        self.origin_weight: torch.Tensor | None = None
        if config.change_from_start:
            # The head's first layer reads [s_t, s_0]: split it, so that s_0's part is one bias per plan
            # (``origin_bias``) rather than a concatenation at every imagined step.
            first = self.change_head.layers[0]
            assert isinstance(first, PackedLinear) and first.bias is not None, first
            features = config.feature_dim
            self.origin_weight = first.weight[features:]
            self.change_head.layers[0] = PackedLinear(first.weight[:features], first.bias)
        block = config.change_size // pooled_size
        cells = torch.arange(config.change_size, device=model.device) // block
        cell_index = (cells[:, None] * pooled_size + cells[None, :]).reshape(-1)
        # (C*C, P*P): each pixel's change probability averaged into its block's cell, as one GEMM.
        self.pool = (F.one_hot(cell_index, pooled_size**2).to(torch.float32) / block**2).to(dtype)

    def imagine_step(self, deter: torch.Tensor, stoch: torch.Tensor, action: torch.Tensor,
                     uniform: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One prior step with the given uniforms (N, G) (see ``PackedRSSM.img_step``)."""
        return self.rssm.img_step(deter, stoch, action, uniform)

    def origin_bias(self, origin: torch.Tensor) -> torch.Tensor:
        """s_0's features (1, F) in the packing dtype -> the change head's first-layer bias for that s_0 (1, H),
        for ``pooled_change`` (a head with ``change_from_start`` only)."""
        assert self.origin_weight is not None, "this world model's change head does not read s_0"
        first = self.change_head.layers[0]
        assert isinstance(first, PackedLinear) and first.bias is not None
        return torch.addmm(first.bias, origin, self.origin_weight)

    def pooled_change(self, deter: torch.Tensor, stoch: torch.Tensor, origin_bias: torch.Tensor | None = None
                      ) -> torch.Tensor:
        """r_theta(c | s[, s_0]) average-pooled to cells (N, P*P), as ``ChangeEnsemble.pool(WorldModel.change(s,
        s_0))``; their mean is the changed fraction of the image. ``origin_bias`` (``origin_bias(s_0)``) is
        needed, and only read, when the head reads the start state."""
        inputs = torch.cat([deter, stoch], -1)
        if self.origin_weight is None:
            return torch.sigmoid(self.change_head(inputs)) @ self.pool
        assert origin_bias is not None, "this world model's change head reads the trajectory's first state s_0"
        first, *rest = self.change_head.layers
        hidden = torch.addmm(origin_bias.expand(inputs.shape[0], -1), inputs, first.weight)  # type: ignore[union-attr]
        for layer in rest:
            hidden = layer(hidden)
        return torch.sigmoid(hidden) @ self.pool


def _entropy(logits: torch.Tensor) -> torch.Tensor:
    log_probs = short_log_softmax(logits)
    return -(log_probs.exp() * log_probs).sum((-1, -2)).mean()
