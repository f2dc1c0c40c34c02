"""The dashboard in a real Chromium against a live lab: signing in, creating runs, the runs table and a run's page."""

from __future__ import annotations

import pytest

from benchmarks.live import LiveServer
from tests.web.live import chromium, save_screenshot

pytestmark = pytest.mark.browser

TOKEN_KEY = "alan.operatorToken"


def stored_token(page) -> str | None:
    return page.evaluate(f"localStorage.getItem('{TOKEN_KEY}')")


def sign_in(page, token: str) -> None:
    page.fill("#signin-token", token)
    page.click("#signin-submit")
    page.wait_for_selector("#operator:has-text('operator:')")


def test_sign_in_wrong_token_then_right(tmp_path):
    with LiveServer(tmp_path / "data", viser=False) as lab, chromium() as browser:
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        errors: list[str] = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(lab.url + "/")

        # A wrong token: the panel stays and says why, the app stays hidden, nothing is kept.
        page.fill("#signin-token", "not-a-token")
        page.click("#signin-submit")
        page.wait_for_selector("#signin-error:has-text('That token was refused (403: this token belongs to no operator)')")
        assert page.is_visible("#signin") and not page.is_visible("#app")
        assert stored_token(page) is None
        save_screenshot(page, "sign-in")

        # The lab not answering reads differently from a refusal.
        page.route("**/api/session", lambda route: route.abort())  # sign-in opens the session there
        page.fill("#signin-token", lab.token)
        page.click("#signin-submit")
        page.wait_for_selector("#signin-error:has-text('did not answer')")
        assert stored_token(page) is None
        page.unroute("**/api/session")

        # The right token: signed in, the app shows, the token is kept across a reload.
        sign_in(page, lab.token)
        assert not page.is_visible("#signin") and page.is_visible("#app")
        assert page.text_content("#signin-error") == ""
        assert stored_token(page) == lab.token
        page.reload()
        page.wait_for_selector("#operator:has-text('operator: operator')")
        assert not page.is_visible("#signin")

        # A kept token that the lab now refuses is removed at load, and the panel says so.
        page.evaluate(f"localStorage.setItem('{TOKEN_KEY}', 'revoked-token')")
        page.reload()
        page.wait_for_selector("#signin-error:has-text('no longer accepted')")
        assert stored_token(page) is None and not page.is_visible("#app")
        sign_in(page, lab.token)

        # Signing out forgets the token and asks again.
        page.click("#sign-out")
        page.wait_for_selector("#signin:not([hidden])")
        assert stored_token(page) is None
        assert errors == []


def test_create_runs_and_open_a_run_page(explorable_data):
    with LiveServer(explorable_data, viser=False) as lab, chromium() as browser:
        page = browser.new_page(viewport={"width": 1500, "height": 950})
        errors: list[str] = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(lab.url + "/")
        sign_in(page, lab.token)
        page.wait_for_selector("#runs-empty:has-text('No runs yet')")
        # The header links to the Viser view on the port the lab was started with.
        page.wait_for_function(f"document.getElementById('viser-link').href === '{lab.viser_url}/'", polling=200)
        # The pause/play buttons draw SVG icons, not font glyphs.
        assert page.eval_on_selector("#player-play", "(b) => b.querySelector('svg.icon-play') !== null")

        # Bad input reads as sentences, and an error goes once the form changes.
        page.select_option("#run-kitchen", "kitchen1")
        page.select_option("#run-target", "cabinet")
        page.uncheck("#run-methods input[value=alan]")
        page.click("#run-create")
        page.wait_for_selector("#new-run-error:has-text('Choose at least one method.')")
        page.check("#run-methods input[value=random]")
        assert page.text_content("#new-run-error") == ""
        page.fill("#run-trajectories", "20000")
        page.click("#run-create")
        page.wait_for_selector("#new-run-error:has-text('Trajectories must be at most 10000.')")
        assert lab.api("GET", "/runs") == []
        page.fill("#run-trajectories", "3")
        assert page.text_content("#new-run-error") == ""

        # A smoke run of the random method, created and started from the form.
        page.select_option("#run-preset", "smoke")
        page.fill("#run-seeds", "0")
        page.click("#run-create")
        row = page.wait_for_selector("#runs-table tbody tr")
        run_id = int(row.get_attribute("data-run"))
        assert page.is_hidden("#runs-empty")
        runs = lab.api("GET", "/runs")
        assert [(run["id"], run["method"], run["target"], run["preset"]) for run in runs] == [(run_id, "random", "cabinet", "smoke")]

        # Progress arrives on the event stream and moves the bar without a reload.
        row_selector = f"#runs-table tr[data-run='{run_id}']"
        assert page.text_content(f"{row_selector} td.operator") == runs[0]["operator"] == "operator"
        page.wait_for_function(
            f"document.querySelector('#runs-table tr[data-run=\"{run_id}\"] progress').value > 0", polling=200, timeout=240_000)
        # The run's page, opened while it runs, follows it live: its status and bar move on their own.
        page.click(f"{row_selector} td:nth-child(3)")
        page.wait_for_selector("#page-run.active")
        page.evaluate("""() => { window.runStates = [];
          const note = () => { const s = document.getElementById('run-status').textContent;
            const v = document.getElementById('run-progress').value;
            if (!window.runStates.length || window.runStates.at(-1).join() !== [s, v].join()) window.runStates.push([s, v]); };
          note(); new MutationObserver(note).observe(document.getElementById('page-run'), { subtree: true, childList: true,
            characterData: true, attributes: true }); setInterval(note, 100); }""")
        lab.wait_for(lambda: lab.api("GET", f"/runs/{run_id}")["status"] == "finished", 300, "the smoke run to finish")
        page.wait_for_selector("#run-status:has-text('finished')", timeout=30_000)
        states = [state for state in page.evaluate("window.runStates") if state[0]]  # "" before the page loaded
        assert states[0][0] == "running" and states[-1] == ["finished", 1], states
        assert page.eval_on_selector("#run-eta", "(n) => n.textContent") == "–"

        page.click("nav a[data-page=runs]")
        page.wait_for_selector(f"{row_selector} td.status-finished", timeout=30_000)
        page.wait_for_selector(f"{row_selector} td.trajectories:has-text('3 / 3')")
        assert page.text_content(f"{row_selector} td.elapsed").endswith(" s")
        assert page.text_content(f"{row_selector} td.human-successes") == "0 of 0 labelled"
        headers = page.eval_on_selector_all("#runs-table th", "(cells) => cells.map((cell) => cell.textContent)")
        assert "oracle successes" in headers and "human successes" in headers
        save_screenshot(page, "dashboard")
        # While a run goes, its ETA is what its progress so far extrapolates to.
        times = page.evaluate("""async () => { const { runTimes, duration } = await import('/js/ui.js');
            const started = Date.parse('2026-01-01T10:00:00Z'), now = started + 60_000;
            const running = runTimes({ status: 'running', started_at: '2026-01-01T10:00:00Z', progress: 0.25 }, now);
            const done = runTimes({ status: 'finished', started_at: '2026-01-01T10:00:00Z', finished_at: '2026-01-01T10:02:05Z', progress: 1 }, now);
            return [running.elapsed, running.eta, duration(running.eta), done.elapsed, done.eta, duration(3725)]; }""")
        assert times == [60, 180, "3 min 00 s", 125, None, "1 h 02 min"]

        # Clicking the row opens the run's page: config, progress, metrics, trajectories, checkpoints.
        page.click(f"{row_selector} td:nth-child(3)")
        page.wait_for_selector("#page-run.active")
        assert page.text_content("#run-title") == f"#{run_id} random kitchen1/cabinet seed 0"
        assert page.text_content("#run-status") == "finished"
        assert '"method": "random"' in page.text_content("#run-config")
        page.wait_for_selector("#run-trajectory-grid figure >> nth=2")
        cards = page.eval_on_selector_all("#run-trajectory-grid figure", "(figures) => figures.map((f) => f.querySelectorAll('img').length)")
        assert cards == [2, 2, 2], "first and last frame of each trajectory"
        page.wait_for_function("document.querySelectorAll('#run-metrics .panel').length >= 2")
        checkpoints = lab.api("GET", f"/runs/{run_id}/checkpoints")
        if checkpoints:
            page.wait_for_selector(f"#run-checkpoints td:has-text('{checkpoints[-1]['step']}')")
        else:
            page.wait_for_selector("#run-no-checkpoints:not([hidden])")
        page.wait_for_selector("#run-no-trials:not([hidden])")
        page.wait_for_function("[...document.querySelectorAll('#run-trajectory-grid img')].every((img) => img.complete && img.naturalWidth > 0)")
        save_screenshot(page, "run", full_page=True)
        # A trajectory card opens it in the labelling page.
        first = page.get_attribute("#run-trajectory-grid figure", "data-trajectory")
        page.click("#run-trajectory-grid figure")
        page.wait_for_selector(f"#label-queue li.current[data-trajectory='{first}']")
        assert errors == []
