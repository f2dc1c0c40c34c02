"""Runs tests/export/lerobot_validate.py in the validator venv (``make lerobot-venv``) on an exported dataset."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
VALIDATOR_PYTHON = ROOT / ".venv-lerobot" / "bin" / "python"
SCRIPT = Path(__file__).with_name("lerobot_validate.py")
VIDEO_PSNR = 30.0
"""The lowest PSNR (dB) a frame decoded from the AV1 video may have against the stored frame; every
feature other than a video is compared for equality."""


def write_expected(path: Path, features: dict[str, list[np.ndarray]], tasks: list[str], metadata: list[dict],
                   video_psnr: float = VIDEO_PSNR) -> Path:
    """The .npz the validator compares the dataset with: each feature's frames of every episode in order."""
    lengths = [len(frames) for frames in next(iter(features.values()))]
    np.savez(path, lengths=np.array(lengths), tasks=np.array(tasks), episode_metadata=json.dumps(metadata),
             video_psnr=np.float64(video_psnr), **{f"feature/{key}": np.concatenate(parts) for key, parts in features.items()})
    return path


def validate(root: Path, expected: Path) -> dict:
    """lerobot 0.4.4 loads ``root`` offline and every frame equals ``expected``; returns the validator's summary."""
    if not VALIDATOR_PYTHON.exists():
        if os.environ.get("CI"):
            pytest.fail("CI builds the lerobot validator venv (.ci/run: make lerobot-venv), yet .venv-lerobot is absent")
        pytest.skip("the lerobot validator venv is absent: `make lerobot-venv` builds .venv-lerobot (.ci/run does)")
    env = {key: value for key, value in os.environ.items() if not key.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env |= {"HF_HUB_OFFLINE": "1", "HF_HOME": str(root.parent / "hf-home"), "HF_DATASETS_CACHE": str(root.parent / "hf-cache")}
    result = subprocess.run([str(VALIDATOR_PYTHON), str(SCRIPT), str(root), str(expected)], capture_output=True,
                            text=True, env=env, timeout=900)
    assert result.returncode == 0, f"lerobot could not read the export:\n{result.stderr[-6000:]}"
    return json.loads(result.stdout.strip().splitlines()[-1])
