"""Fixtures of the browser tests: skip cleanly where Chromium is not installed; a small robot segmenter."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.web.live import CHROMIUM


@pytest.fixture(autouse=True)
def _needs_chromium(request) -> None:
    if request.node.get_closest_marker("browser") and not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is not installed (.ci/run installs it)")


@pytest.fixture
def explorable_data(tmp_path, install_segmenter) -> Path:
    """A fresh data directory that already holds a robot segmenter."""
    data = tmp_path / "data"
    install_segmenter(data)
    return data
