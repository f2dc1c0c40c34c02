"""Shared kitchen fixtures: one environment per setting for the whole session (building one costs seconds)."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

SETTINGS = [
    ("kitchen1", "cabinet"), ("kitchen1", "knife"), ("kitchen1", "pan"),
    ("kitchen2", "shelf"), ("kitchen2", "pot"), ("kitchen2", "fridge"),
]
IMAGE_SIZE = 48


@pytest.fixture(scope="session")
def kitchen_envs():
    """A cache of AlanKitchenEnv per (kitchen, target), small images; closed at the end of the session."""
    from core.kitchen import AlanKitchenEnv

    envs: dict[tuple[str, str], AlanKitchenEnv] = {}

    def get(kitchen: str, target: str):
        if (kitchen, target) not in envs:
            envs[kitchen, target] = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=IMAGE_SIZE)
        return envs[kitchen, target]

    yield get
    for env in envs.values():
        env.close()
