"""Run directories, the saved config and atomic checkpoints (networks, optimisers, RNG state, counters)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch

from core.explore.presets import ExploreConfig

CHECKPOINT_NAME = "checkpoint.pt"
CONFIG_NAME = "config.json"


def run_dir(data_dir: Path, run_id: int) -> Path:
    """``<data_dir>/runs/<run_id>/``, created on first use."""
    path = data_dir / "runs" / str(run_id)
    path.mkdir(parents=True, exist_ok=True)
    return path


def save_config(directory: Path, config: ExploreConfig) -> Path:
    path = directory / CONFIG_NAME
    _atomic_write_bytes(path, config.to_json().encode())
    return path


def load_config(directory: Path) -> ExploreConfig:
    return ExploreConfig.from_dict(json.loads((directory / CONFIG_NAME).read_text()))


def save_checkpoint(directory: Path, payload: dict[str, Any]) -> Path:
    """Write ``payload`` (state dicts, RNG states, counters) so that a kill at any moment leaves
    either the previous checkpoint or this one, never a torn file."""
    path = directory / CHECKPOINT_NAME
    temporary = path.with_suffix(".tmp")
    with open(temporary, "wb") as handle:
        torch.save(payload, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)
    return path


def load_checkpoint(directory: Path) -> dict[str, Any] | None:
    """The last checkpoint of the run, or None when it has none yet."""
    path = directory / CHECKPOINT_NAME
    if not path.exists():
        return None
    return torch.load(path, map_location="cpu", weights_only=False)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_bytes(data)
    os.replace(temporary, path)
