"""The Viser view in a real Chromium against a live lab: the 3D canvas renders, and a GUI button starts a run."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from benchmarks.live import LiveServer
from tests.web.live import chromium, save_screenshot

pytestmark = pytest.mark.browser


def test_viser_view_renders_and_starts_a_run(explorable_data):
    with LiveServer(explorable_data, viser=True) as lab, chromium() as browser:
        lab.wait_for(lambda: lab.api("GET", "/health")["viser"] == "ready", 180, "the Viser scene to be built")
        page = browser.new_page(viewport={"width": 1100, "height": 720})
        page.goto(lab.viser_url + "/")
        start = page.get_by_role("button", name="Start run")
        start.wait_for(timeout=120_000)
        # The kitchen opens with its first object picked: the panel says so and a run can start.
        page.wait_for_selector("text=Target (mask): kitchen1 / cabinet", timeout=120_000)

        # WebGL (SwiftShader) has drawn the kitchen: the canvas is far from one flat colour. One page
        # screenshot serves both checks (software WebGL makes every frame slow on a small machine).
        # Viser keeps a 0x0 helper canvas beside the one three.js draws on.
        page.wait_for_function(
            "[...document.querySelectorAll('canvas')].some((c) => c.width > 100 && c.height > 100)",
            polling=500,
            timeout=60_000,
        )
        box = page.evaluate(
            "(() => { const c = [...document.querySelectorAll('canvas')].find((c) => c.width > 100);"
            " const r = c.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })()"
        )
        shot = np.asarray(Image.open(io.BytesIO(page.screenshot(timeout=120_000))).convert("RGB"))
        save_screenshot(shot, "viser")
        x, y, width, height = (int(round(value)) for value in box)
        pixels = shot[y:y + height, x:x + width].mean(axis=-1)
        assert pixels.size > 100 * 100 and pixels.std() > 10.0, f"the 3D canvas looks blank (pixel std {pixels.std():.1f})"

        # Clicking the panel's button makes the server create (and queue) a run for the picked object.
        assert lab.api("GET", "/runs") == []
        start.dispatch_event("click")
        runs = lab.wait_for(lambda: lab.api("GET", "/runs"), 120, "the run started from the Viser view")
        assert [(run["kitchen"], run["target"], run["method"], run["preset"]) for run in runs] == [
            ("kitchen1", "cabinet", "alan", "smoke")
        ]
        page.wait_for_selector(f"text=Started run(s) #{runs[0]['id']}", timeout=120_000)
        run = lab.api("GET", f"/runs/{runs[0]['id']}")
        assert run["job_id"] is not None, run
        if run["status"] in ("queued", "running"):
            lab.api("POST", f"/runs/{run['id']}/stop")
