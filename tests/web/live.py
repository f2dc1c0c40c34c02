"""Debian's Chromium to drive a live lab (``benchmarks.live.LiveServer``), and the README's screenshots."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
]
SCREENSHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"


@contextlib.contextmanager
def chromium() -> Iterator[object]:
    """Debian's Chromium under playwright with the flags of shared/DESIGN.md (WebGL in software)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def save_screenshot(page_or_pixels, name: str, full_page: bool = False) -> None:
    """With ``ALAN_SCREENSHOTS=1``, keep a screenshot (of a page, or pixels already taken) as
    docs/screenshots/<name>.png, which the README shows; ``full_page`` takes all of a long page."""
    if os.environ.get("ALAN_SCREENSHOTS") != "1":
        return
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    if isinstance(page_or_pixels, np.ndarray):
        Image.fromarray(page_or_pixels).save(path)
    else:
        page_or_pixels.screenshot(path=str(path), full_page=full_page)
