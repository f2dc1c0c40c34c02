"""Fixtures for the goal tests: one torch thread and a private data directory per test."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _data_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ALAN_DATA", str(tmp_path / "data"))
    return tmp_path / "data"
