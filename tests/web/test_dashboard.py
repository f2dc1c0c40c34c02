"""The dashboard in a real Chromium against a live lab: token, a smoke run, keyboard labels, curves, goals."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from benchmarks.live import LiveServer
from tests.web.live import chromium, save_screenshot

pytestmark = pytest.mark.browser


def _png(seed: int) -> bytes:
    pixels = np.random.default_rng(seed).integers(0, 255, size=(96, 120, 3), dtype=np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def test_operator_flow_through_the_dashboard(explorable_data):
    with LiveServer(explorable_data, viser=False) as lab, chromium() as browser:
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        errors: list[str] = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(lab.url + "/")

        # The token is asked once, then kept in localStorage across reloads.
        page.fill("#token-input", lab.token)
        page.click("#token-form button[type=submit]")
        page.wait_for_selector("#operator:has-text('operator:')")
        page.reload()
        page.wait_for_selector("#operator:has-text('operator:')")
        assert not page.is_visible("#token-dialog")
        # The header links to the Viser view on the port the lab was started with.
        page.wait_for_function(f"document.getElementById('viser-link').href === '{lab.viser_url}/'", polling=200)

        # A smoke run of the random method, created and started from the form.
        page.select_option("#run-kitchen", "kitchen1")
        page.select_option("#run-target", "cabinet")
        page.uncheck("#run-methods input[value=alan]")
        page.check("#run-methods input[value=random]")
        page.select_option("#run-preset", "smoke")
        page.fill("#run-seeds", "0")
        page.fill("#run-trajectories", "2")
        page.click("#run-create")
        row = page.wait_for_selector("#runs-table tbody tr")
        run_id = int(row.get_attribute("data-run"))
        runs = lab.api("GET", "/runs")
        assert [(run["id"], run["method"], run["target"], run["preset"]) for run in runs] == [(run_id, "random", "cabinet", "smoke")]

        # Progress arrives on the event stream and moves the bar without a reload.
        page.wait_for_function(
            f"document.querySelector('#runs-table tr[data-run=\"{run_id}\"] progress').value > 0",
            polling=500,
            timeout=240_000,
        )
        lab.wait_for(lambda: lab.api("GET", f"/runs/{run_id}")["status"] == "finished", 300, "the smoke run to finish")
        page.wait_for_selector(f"#runs-table tr[data-run='{run_id}'] td.status-finished", timeout=30_000)
        finished = lab.api("GET", f"/runs/{run_id}")
        assert finished["trajectory_count"] == finished["total_trajectories"] == 2, finished
        page.wait_for_selector(f"#runs-table tr[data-run='{run_id}'] td.trajectories:has-text('2 / 2')")
        save_screenshot(page, "dashboard")

        # Labelling with the keyboard: S labels the current trajectory and moves to the next one.
        page.click("nav a[data-page=label]")
        page.wait_for_selector("#label-queue li.current")
        first = int(page.get_attribute("#label-queue li.current", "data-trajectory"))
        page.keyboard.press("ArrowRight")
        page.wait_for_selector("#player-step:has-text('1 /')")
        page.click("#player-overlay")
        page.wait_for_function("document.getElementById('player-frame').src.includes('overlay')")
        page.click("#player-overlay")
        page.keyboard.press("s")
        page.wait_for_selector("#toast.show:has-text('Saved')")
        page.wait_for_function(f"document.querySelector('#label-queue li.current').dataset.trajectory != '{first}'")
        save_screenshot(page, "labelling")
        detail = lab.api("GET", f"/trajectories/{first}")
        assert [(label["labeller"], label["success"]) for label in detail["all_labels"]] == [("operator", True)]
        page.wait_for_selector("#label-counts td.count:has-text('1')")
        # K goes back to the labelled trajectory; F changes its label.
        page.keyboard.press("k")
        page.wait_for_function(f"document.querySelector('#label-queue li.current').dataset.trajectory == '{first}'")
        page.keyboard.press("f")
        page.wait_for_selector("#toast.show:has-text('no success')")
        detail = lab.api("GET", f"/trajectories/{first}")
        assert [label["success"] for label in detail["all_labels"]] == [False]
        page.keyboard.press("k")
        page.keyboard.press("s")
        page.wait_for_selector("#toast.show:has-text('trajectory')")

        # The human-label curve counts the success just given; the runs table's compare opens it.
        page.click("nav a[data-page=runs]")
        page.check(f"#runs-table tr[data-run='{run_id}'] input[type=checkbox]")
        page.click("#compare")
        page.wait_for_selector("#page-explore.active")
        assert page.eval_on_selector_all("#explore-runs option:checked", "options => options.map((o) => o.value)") == [str(run_id)]
        page.select_option("#explore-source", "human")
        page.wait_for_function(
            "(() => { const d = document.getElementById('chart-successes').data;"
            " return d && d.some((t) => t.mode === 'lines' && Math.max(...t.y) >= 1); })()",
            timeout=30_000,
        )
        # The simulator's account of each trajectory: target displacement, contact, grasp held, two points each.
        page.wait_for_function(
            "(() => { const d = document.getElementById('chart-interaction').data;"
            " return d && d.length === 3 && d.every((t) => t.x.length === 2); })()",
            timeout=30_000,
        )

        # A goal image, uploaded through the form, is stored, validated and listed.
        page.click("nav a[data-page=goals]")
        page.select_option("#goal-kitchen", "kitchen1")
        page.select_option("#goal-target", "cabinet")
        page.set_input_files("#goal-file", files=[{"name": "goal.png", "mimeType": "image/png", "buffer": _png(1)}])
        page.click("#goal-upload button[type=submit]")
        page.wait_for_selector("#goal-list figure.selected")
        goals = lab.api("GET", "/goals")
        assert [(goal["kitchen"], goal["target"], goal["source"]) for goal in goals] == [("kitchen1", "cabinet", "uploaded")]
        page.set_input_files("#goal-file", files=[{"name": "goal.png", "mimeType": "image/png", "buffer": b"not a png"}])
        page.click("#goal-upload button[type=submit]")
        page.wait_for_selector("#goal-error:not(:empty)")
        assert len(lab.api("GET", "/goals")) == 1
        assert errors == []
