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
    """A cache of AlanKitchenEnv per (kitchen, target), small images, made through gymnasium.make (so
    they carry their spec) and unwrapped; closed at the end of the session."""
    import gymnasium as gym

    from core.kitchen import ENV_ID

    envs = {}

    def get(kitchen: str, target: str):
        if (kitchen, target) not in envs:
            envs[kitchen, target] = gym.make(ENV_ID, kitchen=kitchen, target=target, image_size=IMAGE_SIZE).unwrapped
        return envs[kitchen, target]

    yield get
    for env in envs.values():
        env.close()
