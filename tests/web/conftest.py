"""Fixtures of the browser tests: skip cleanly where Chromium is not installed."""

from __future__ import annotations

import os

import pytest

from tests.web.live import CHROMIUM


@pytest.fixture(autouse=True)
def _needs_chromium() -> None:
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is not installed (.ci/run installs it)")
