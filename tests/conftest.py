"""Suite-wide fixtures: offscreen rendering, one thread for torch, and no test leaks environment changes."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("ALAN_TORCH_THREADS", "1")


@pytest.fixture(scope="session", autouse=True)
def isolated_data_dir(tmp_path_factory):
    """Tests that name no data directory write under a temporary one, never into ./data."""
    previous = os.environ.get("ALAN_DATA")
    os.environ["ALAN_DATA"] = str(tmp_path_factory.mktemp("alan-data"))
    yield
    if previous is None:
        os.environ.pop("ALAN_DATA", None)
    else:
        os.environ["ALAN_DATA"] = previous


@pytest.fixture(autouse=True)
def restore_environment():
    """``Lab.open`` points ``ALAN_DATA`` at its lab's folder for the jobs it runs; undo that after each test."""
    saved = dict(os.environ)
    yield
    for name in set(os.environ) - set(saved):
        del os.environ[name]
    for name, value in saved.items():
        if os.environ.get(name) != value:
            os.environ[name] = value
