"""On real kitchen trajectories (expert and random, sim-truth change labels) the world-model loss falls."""

from __future__ import annotations

import pytest
import torch

from core.models import WorldModel, WorldModelConfig, batch_to_tensors
from tests.core.models.kitchen_data import kitchen_trajectories


@pytest.mark.slow
def test_world_model_loss_falls_on_kitchen_trajectories():
    data = batch_to_tensors(kitchen_trajectories(count=3, steps=8, image_size=64, seed=0), torch.device("cpu"))
    assert data["change"].sum() > 0, "the expert trajectory should open the cabinet"
    config = WorldModelConfig.tiny(obs_size=64)
    torch.manual_seed(0)
    model = WorldModel(config)
    history = [model.update(data)[0] for _ in range(40)]
    first, last = history[0], history[-1]
    assert last["loss/world_model"] < 0.6 * first["loss/world_model"], (first, last)
    assert last["loss/image"] < first["loss/image"], (first, last)
    assert last["loss/change"] < 0.8 * first["loss/change"], (first, last)
