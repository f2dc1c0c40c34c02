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
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # WebGL through ANGLE on Mesa's llvmpipe (EGL, as MuJoCo renders here), not SwiftShader: with the
    # kitchen in the Viser view, Chromium's GPU process is busy about one core either way, and llvmpipe
    # draws 2.5 times the frames in it (66 against 27 frames in 40 s idle). The two-browser Viser test took
    # 182 s instead of 636 s on 2 cores beside two exploration runs. SwiftShader stays the fallback.
    "--use-gl=angle",
    "--use-angle=gl-egl",
    "--ignore-gpu-blocklist",
    "--enable-unsafe-swiftshader",
    # A GPU process that a loaded machine holds up is slow, not hung: never killed for it.
    "--disable-gpu-watchdog",
]
SCREENSHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"


@contextlib.contextmanager
def chromium() -> Iterator[object]:
    """Debian's Chromium under playwright, WebGL in software (``CHROMIUM_ARGS``; shared/DESIGN.md's
    SwiftShader flags were the first choice). ``ALAN_CHROMIUM_ARGS`` adds flags, to debug a browser test
    (``--enable-logging=stderr --v=0`` with ``DEBUG=pw:browser`` shows Chromium's own log)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        extra = os.environ.get("ALAN_CHROMIUM_ARGS", "").split()
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS + extra)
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
