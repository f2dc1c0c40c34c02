"""Fixtures for the model tests: one torch thread, a private data directory, one trained tiny model."""

from __future__ import annotations

import pytest
import torch

from tests.core.models.synthetic import trained_tiny_world_model


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _data_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ALAN_DATA", str(tmp_path / "data"))
    return tmp_path / "data"


@pytest.fixture(scope="session")
def trained_world_model():
    """A tiny world model trained on the pushing world -> (model, per-update metrics)."""
    return trained_tiny_world_model()
