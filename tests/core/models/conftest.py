"""Fixtures for the model tests: one torch thread, one trained tiny model."""

from __future__ import annotations

import pytest
import torch

from tests.core.models.synthetic import trained_tiny_world_model


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def trained_world_model():
    """A tiny world model trained on the pushing world -> (model, per-update metrics)."""
    return trained_tiny_world_model()
