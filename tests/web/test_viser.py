"""The Viser view in a real Chromium against a live lab: two browsers at once, a token sign-in, an object picked in 3D."""

from __future__ import annotations

import io

import mujoco
import numpy as np
import pytest
from PIL import Image

from benchmarks.live import LiveServer
from tests.web.live import chromium, save_screenshot

pytestmark = pytest.mark.browser

VIEWPORT = {"width": 1100, "height": 720}
BROWSER_FOV = 75.0
"""viser's default vertical field of view in degrees (``InitialCameraConfig``), which the view keeps."""


def _interior(mask: np.ndarray) -> tuple[int, int]:
    """(x, y) of a mask pixel as far from the mask's edge as erosion finds (a safe place to click)."""
    assert mask.any()
    current = mask
    while True:
        eroded = current.copy()
        eroded[1:, :] &= current[:-1, :]
        eroded[:-1, :] &= current[1:, :]
        eroded[:, 1:] &= current[:, :-1]
        eroded[:, :-1] &= current[:, 1:]
        if not eroded.any():
            break
        current = eroded
    rows, cols = np.nonzero(current)
    return int(cols[len(cols) // 2]), int(rows[len(rows) // 2])


def _where_the_browser_draws(label: str, box: tuple[float, float, float, float], panel_left: float) -> tuple[float, float]:
    """Page coordinates of a pixel showing ``label`` in the browser's 3D canvas (at ``box``), left of the panel.

    MuJoCo renders the kitchen as the view shows it at first (the reset kitchen, from the eye the view
    sets: ``KitchenRenderer.camera_pose``, viser's field of view), with the geom segmentation."""
    from server.viser.scene import KitchenRenderer

    x0, y0, width, height = box
    renderer = KitchenRenderer("kitchen1")
    try:
        eye, lookat = renderer.camera_pose()

        def segment() -> np.ndarray:
            model = renderer.model
            data = mujoco.MjData(model)
            data.qpos[:] = renderer.initial_qpos()
            mujoco.mj_forward(model, data)
            camera = mujoco.MjvCamera()
            camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            forward = lookat - eye
            camera.lookat[:] = lookat
            camera.distance = float(np.linalg.norm(forward))
            camera.azimuth = float(np.degrees(np.arctan2(forward[1], forward[0])))
            camera.elevation = float(np.degrees(np.arcsin(forward[2] / np.linalg.norm(forward))))
            # This process's own renderer, closed below: its model may be changed for the browser's camera.
            model.vis.global_.fovy = BROWSER_FOV
            model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), int(width))
            model.vis.global_.offheight = max(int(model.vis.global_.offheight), int(height))
            with mujoco.Renderer(model, height=int(height), width=int(width)) as segmenter:
                segmenter.enable_segmentation_rendering()
                segmenter.update_scene(data, camera)
                return segmenter.render()

        seg = renderer.call(segment)
        geoms = renderer.objects.geoms[label]
        mask = np.isin(seg[..., 0], geoms) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))
        # Clear of the panel on the right and of viser's software-WebGL notice at the top left.
        mask[:, max(0, int(panel_left - x0) - 10):] = False
        mask[:int(200 - y0), :int(330 - x0)] = False
        x, y = _interior(mask)
        return x0 + x, y0 + y
    finally:
        renderer.close()


def _open(browser, url: str):
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    # Two pages of software WebGL on a small shared machine: every action can take long.
    page.set_default_timeout(180_000)
    page.goto(url + "/")
    page.get_by_role("button", name="Start run").wait_for(timeout=180_000)
    # The kitchen opens with its first object picked.
    page.locator("text=Target (mask): kitchen1 / cabinet").first.wait_for(timeout=180_000)
    return page


def _canvas_box(page) -> tuple[float, float, float, float]:
    # Viser keeps a 0x0 helper canvas beside the one three.js draws on.
    page.wait_for_function(
        "[...document.querySelectorAll('canvas')].some((c) => c.width > 100 && c.height > 100)", polling=500,
        timeout=60_000,
    )
    return tuple(page.evaluate(
        "(() => { const c = [...document.querySelectorAll('canvas')].find((c) => c.width > 100);"
        " const r = c.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })()"
    ))


def _read_only(page) -> bool:
    return page.get_by_role("button", name="Start run").is_disabled() and page.get_by_text("Read-only.").count() > 0


def test_two_browsers_one_signs_in_and_picks_in_3d_the_other_stays_read_only(explorable_data):
    with LiveServer(explorable_data, viser=True) as lab, chromium() as browser:
        lab.wait_for(lambda: lab.api("GET", "/health")["viser"] == "ready", 180, "the Viser view to be built")
        first = _open(browser, lab.viser_url)
        second = _open(browser, lab.viser_url)
        assert _read_only(first) and _read_only(second)
        for name in ("Success", "No success"):
            assert first.get_by_role("button", name=name, exact=True).is_disabled(), name

        # The token box is masked like a password field.
        token = first.locator("xpath=//label[text()='Token']/ancestor::div[2]//input")
        assert token.evaluate("(e) => getComputedStyle(e).webkitTextSecurity") == "disc"

        # A wrong token: refused, said so, and gone from the box.
        token.fill("not-a-token")
        first.get_by_role("button", name="Sign in").click()
        first.locator("text=Sign-in refused: this token belongs to no operator").first.wait_for(timeout=60_000)
        assert token.input_value() == "" and _read_only(first)

        # The lab's first operator's token: signed in, the controls open up.
        token.fill(lab.token)
        token.press("Enter")
        first.locator("text=Signed in as operator").first.wait_for(timeout=60_000)
        start = first.get_by_role("button", name="Start run")
        first.wait_for_function(
            "() => { const b = [...document.querySelectorAll('button')].find((b) => b.textContent.trim() === 'Start run');"
            " return b && !b.disabled; }", polling=200, timeout=60_000,
        )

        # Pick the knife by clicking it in the 3D canvas (WebGL in software).
        box = _canvas_box(first)
        panel_left = first.evaluate(
            "(() => { const t = [...document.querySelectorAll('label')].find((l) => l.textContent === 'Kitchen');"
            " return t.closest('.mantine-ScrollArea-root').getBoundingClientRect().x; })()"
        )
        x, y = _where_the_browser_draws("knife", box, panel_left)
        first.mouse.click(x, y)
        first.locator("text=Target (mask): kitchen1 / knife").first.wait_for(timeout=120_000)
        # Viser's notice that WebGL runs in software would cover part of the screenshots.
        for page in (first, second):
            for close in page.locator(".mantine-Notification-closeButton").all():
                close.click()
        shot = np.asarray(Image.open(io.BytesIO(first.screenshot(timeout=120_000))).convert("RGB"))
        save_screenshot(shot, "viser")
        bx, by, bw, bh = (int(round(value)) for value in box)
        pixels = shot[by:by + bh, bx:bx + bw].mean(axis=-1)
        assert pixels.size > 100 * 100 and pixels.std() > 10.0, f"the 3D canvas looks blank (pixel std {pixels.std():.1f})"

        # A run of the picked object, started as the signed-in operator.
        assert lab.api("GET", "/runs") == []
        # The button is enabled (waited for above); a dispatched click skips playwright's wait for a still
        # page, which software WebGL on a loaded machine can hold off for minutes.
        start.dispatch_event("click")
        runs = lab.wait_for(lambda: lab.api("GET", "/runs"), 120, "the run started from the Viser view")
        assert [(run["kitchen"], run["target"], run["method"], run["preset"]) for run in runs] == [
            ("kitchen1", "knife", "alan", "smoke")
        ]
        first.locator(f"text=Started run(s) #{runs[0]['id']} as operator").first.wait_for(timeout=120_000)

        # The other browser saw none of it: its own object, no operator, no messages, still read-only.
        assert second.locator("text=Target (mask): kitchen1 / cabinet").count() > 0
        assert second.get_by_text("Signed in as").count() == 0 and second.get_by_text("Started run(s)").count() == 0
        assert second.get_by_text("Picked knife").count() == 0
        assert _read_only(second)
        pair = np.concatenate([shot, np.asarray(Image.open(io.BytesIO(second.screenshot(timeout=120_000))).convert("RGB"))], axis=1)
        save_screenshot(pair, "viser-two-browsers")

        # The picked mask large: the panel's close-up of the knife, under the policy camera's view.
        closeup = first.locator("xpath=//*[text()=\"its close-up\"]/following::img[1]")
        closeup.scroll_into_view_if_needed()
        assert closeup.bounding_box()["width"] >= 300, closeup.bounding_box()
        save_screenshot(first, "viser-mask")

        run = lab.api("GET", f"/runs/{runs[0]['id']}")
        if run["status"] in ("queued", "running"):
            stop = lab.client.post(f"/runs/{run['id']}/stop")
            # 202, or 409 where the smoke run finished between the read and the stop (a finished run is not
            # stoppable; CI saw this race on a loaded machine).
            assert stop.status_code == 202 or (
                stop.status_code == 409 and lab.api("GET", f"/runs/{run['id']}")["status"] == "finished"
            ), stop.text
