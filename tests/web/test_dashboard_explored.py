"""The dashboard in Chromium over an explored smoke run: labelling by keyboard with a note, scoring an uploaded
goal's trials by hand while reach progress shows, and reading the training and exploration charts."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from benchmarks.live import LiveServer
from tests.web.live import chromium, save_screenshot

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def png(pixels: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


@pytest.fixture(scope="module")
def lab(explored):
    """A live lab over a copy of the explored run's data directory (the run marked finished), with a
    second smoke ``alan`` run started through the API at once, whose training curves the charts read."""
    from storage import crud
    from storage.db import session_factory

    engine, _store, run_id, _env, data_dir = explored
    with session_factory(engine)() as session:
        crud.update_run(session, run_id, status="finished")
    with LiveServer(data_dir, workers=2, viser=False) as live:
        live.run_id = run_id
        body = {"kitchen": "kitchen1", "target": "cabinet", "method": "alan", "preset": "smoke", "seed": 1}
        live.charted_run_id = live.api("POST", "/runs", body)[0]["id"]
        yield live


@pytest.fixture
def page(lab):
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1500, "height": 1000})
        errors: list[str] = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        # Console errors too, but not the browser's note of a 4xx that a test provokes on purpose.
        page.on("console", lambda message: errors.append(message.text)
                if message.type == "error" and not message.text.startswith("Failed to load resource") else None)
        page.goto(lab.url + "/")
        page.fill("#signin-token", lab.token)
        page.click("#signin-submit")
        page.wait_for_selector("#operator:has-text('operator:')")
        page.errors = errors
        yield page
        assert errors == []


def loaded(page, selector: str, width: int | None = None) -> None:
    """Wait until the image has loaded (at ``width`` pixels, when given)."""
    size = f"=== {width}" if width else "> 0"
    page.wait_for_function(
        f"(() => {{ const img = document.querySelector({selector!r}); return img.complete && img.naturalWidth {size}; }})()",
        timeout=60_000)


def test_label_a_queue_by_keyboard_with_a_note(lab, page):
    run_id = lab.run_id
    total = lab.api("GET", f"/trajectories?run_id={run_id}")["total"]
    page.click("nav a[data-page=label]")
    page.select_option("#label-run", str(run_id))
    page.wait_for_selector(f"#label-left:has-text('{total} of {total} left to label')")
    first = int(page.get_attribute("#label-queue li.current", "data-trajectory"))
    length = lab.api("GET", f"/trajectories/{first}")["length"]

    # The frame is re-rendered at 384² from the stored states; first and last frames sit beside it.
    assert "/render/0.png?size=384" in page.get_attribute("#player-frame", "src")
    loaded(page, "#player-frame", 384)
    loaded(page, "#player-last", 384)
    assert page.get_attribute("#player-last", "src").endswith(f"/render/{length}.png?size=384")
    # A thumbnail per frame; clicking one seeks there; the arrows step.
    assert page.eval_on_selector_all("#player-timeline img", "(imgs) => imgs.length") == length + 1
    page.click(f"#player-timeline img[data-step='{length - 1}']")
    page.wait_for_selector(f"#player-step:has-text('{length - 1} / {length}')")
    assert page.get_attribute("#player-timeline img.current", "data-step") == str(length - 1)
    page.keyboard.press("ArrowRight")
    page.wait_for_selector(f"#player-step:has-text('{length} / {length}')")
    # The change heat map, blended over the re-render.
    page.check("#player-overlay")
    page.wait_for_function("document.getElementById('player-frame').src.includes('/heat.png')")
    loaded(page, "#player-frame", 384)
    save_screenshot(page, "labelling")
    page.uncheck("#player-overlay")
    # Space plays to the end and the button turns into a pause icon while it does.
    page.keyboard.press("k")
    page.keyboard.press("Space")
    page.wait_for_selector("#player-play.playing svg.icon-pause")
    page.wait_for_selector(f"#player-step:has-text('{length} / {length}')", timeout=30_000)
    page.wait_for_selector("#player-play:not(.playing) svg.icon-play")

    # A note typed, then S: the label and its note are saved, the next trajectory opens.
    page.fill("#label-note", "the door swung a little")
    page.click("#player-title")
    page.keyboard.press("s")
    page.wait_for_selector("#toast.show:has-text('with a note')")
    page.wait_for_function(f"document.querySelector('#label-queue li.current').dataset.trajectory != '{first}'")
    labels = lab.api("GET", f"/trajectories/{first}")["all_labels"]
    assert [(label["success"], label["note"]) for label in labels] == [(True, "the door swung a little")]
    page.wait_for_selector(f"#label-left:has-text('{total - 1} of {total} left to label')")
    assert page.input_value("#label-note") == ""
    page.keyboard.press("f")
    page.wait_for_selector(f"#label-left:has-text('{total - 2} of {total} left to label')")

    # The run filter survives a reload; blind mode hides the run's number and method everywhere.
    page.reload()
    page.wait_for_selector("#operator:has-text('operator:')")
    page.click("nav a[data-page=label]")
    page.wait_for_selector("#label-queue li.current")
    assert page.input_value("#label-run") == str(run_id)
    page.check("#label-blind")
    texts = page.eval_on_selector_all("#label-queue li, #label-run option, #player-title",
                                      "(nodes) => nodes.map((n) => n.textContent)")
    assert not any(f"#{run_id}" in text or "alan" in text or "trajectory " in text for text in texts), texts
    assert any(text.startswith("run A kitchen1/cabinet") for text in texts), texts
    page.uncheck("#label-blind")


def test_score_an_uploaded_goals_trials_by_hand_while_watching_reach_progress(lab, page, explored):
    _engine, store, run_id, _env, _data = explored
    page.click("nav a[data-page=goals]")
    page.wait_for_selector("#goal-upload")
    assert page.is_hidden("#goal-change"), "no goal chosen yet, so no change cells shown"
    page.select_option("#goal-kitchen", "kitchen1")
    page.select_option("#goal-target", "cabinet")
    # A text file named .png: the lab's own words, and the error goes once another file is chosen.
    page.set_input_files("#goal-file", files=[{"name": "notes.png", "mimeType": "image/png", "buffer": b"shopping: eggs\n" * 8}])
    page.click("#goal-upload button[type=submit]")
    page.wait_for_selector("#goal-error:has-text('its bytes are not an image')")
    assert "BytesIO" not in page.text_content("#goal-error")
    goal_frame = png(np.asarray(store.load(run_id, 3).frames[4]))
    page.set_input_files("#goal-file", files=[{"name": "goal.png", "mimeType": "image/png", "buffer": goal_frame}])
    assert page.text_content("#goal-error") == ""
    page.click("#goal-upload button[type=submit]")
    page.wait_for_selector("#goal-list figure.selected")
    goal_id = int(page.get_attribute("#goal-list figure.selected", "data-goal"))
    # What the default phi compares for it: its change cells against a trial's start, tinted over the goal.
    page.wait_for_selector("#goal-change figcaption:has-text('φ = change compares')")
    assert page.get_attribute("#goal-change img", "src") == f"/api/goals/{goal_id}/change.png"

    # Reach it, watching the progress the job reports trial by trial.
    page.evaluate("""() => { window.reachSteps = [];
      new MutationObserver(() => document.querySelectorAll('#reach-progress .reach-step').forEach((n) => {
        if (window.reachSteps.at(-1) !== n.textContent) window.reachSteps.push(n.textContent); }))
        .observe(document.getElementById('reach-progress'), { subtree: true, childList: true, characterData: true }); }""")
    page.select_option("#reach-runs", str(run_id))
    page.select_option("#reach-features", "pixels")
    page.select_option("#reach-protocol", "1x2")
    page.click("#reach-start")
    page.wait_for_selector("#reach-progress .reach-job progress")
    page.wait_for_selector("#reach-progress .reach-step:has-text('finished')", timeout=300_000)
    steps = page.evaluate("window.reachSteps")
    assert "trial 1 / 2" in steps and steps.index("trial 1 / 2") < steps.index("finished"), steps
    assert page.eval_on_selector("#reach-progress progress", "(bar) => bar.value") == 1

    # Uploaded goals have no oracle: the trials read "unscored" until an operator scores them.
    page.wait_for_selector("#reach-trials figure >> nth=1")
    assert page.eval_on_selector_all("#reach-trials .verdict", "(nodes) => nodes.map((n) => n.textContent)") == ["unscored"] * 2
    assert page.text_content("#reach-unscored") == "2 trials, 2 unscored"
    page.click("#reach-trials figure:nth-child(1) button.good")
    page.wait_for_selector("#reach-trials figure:nth-child(1) .verdict:has-text('human ✓')")
    page.click("#reach-trials figure:nth-child(2) button.bad")
    page.wait_for_selector("#reach-trials figure:nth-child(2) .verdict:has-text('human ✗')")
    page.wait_for_selector("#reach-unscored:has-text('0 unscored')")
    trials = lab.api("GET", f"/reach?goal_id={goal_id}")
    assert [(trial["oracle_success"], trial["human_success"]) for trial in trials] == [(None, True), (None, False)]
    # The results table counts them by the operators' verdicts.
    page.wait_for_selector("#reach-table td[data-target=cabinet]:has-text('human 50 % (1/2)')")

    # A trial large, beside its goal, at its final frame; it plays back.
    page.click("#reach-trials figure:nth-child(1) img")
    page.wait_for_selector("#reach-view:not([hidden])")
    assert page.get_attribute("#reach-goal-large", "src").endswith(f"/goals/{goal_id}/image.png")
    page.wait_for_selector("#reach-frame-caption:has-text('final frame')")
    loaded(page, "#reach-goal-large")
    page.click("#reach-play")
    page.wait_for_selector("#reach-play.playing")
    page.wait_for_selector("#reach-frame-caption:has-text('final frame')", timeout=30_000)
    assert page.text_content("#reach-verdict") == "human ✓"
    # Which exploration trajectory the trial replayed, and that trajectory's phase.
    goal_info = lab.api("GET", f"/trajectories/{trials[0]['trajectory_id']}")["info"]["goal"]
    phase = {"random": "of the random phase", "explore": "explored"}[goal_info["source_phase"]]
    source = page.text_content("#reach-source")
    assert source.startswith(f"replays trajectory {goal_info['source_index']}, {phase}"), source
    assert f"retrieval {goal_info['rank'] + 1} · matched at step {goal_info['matched_step']}" in source, source
    loaded(page, "#reach-frame-large")  # the final frame's render, not a frame still on its way
    save_screenshot(page, "goals", full_page=True)


def test_read_the_training_and_exploration_charts(lab, page):
    run_id = lab.charted_run_id
    lab.wait_for(lambda: lab.api("GET", f"/runs/{run_id}")["status"] == "finished", 600, "the charted smoke run to finish")
    names = {point["name"] for point in lab.api("GET", f"/metrics/runs/{run_id}")}
    page.goto(f"{lab.url}/#explore?runs={run_id}")
    wanted = [prefix for prefix in ("loss/", "explore/", "plan/", "time/") if any(name.startswith(prefix) for name in names)]
    assert wanted == ["loss/", "explore/", "plan/", "time/"], names
    page.wait_for_function(f"document.querySelectorAll('#chart-training .panel .chart.js-plotly-plot').length === {len(wanted)}")
    shown = page.eval_on_selector_all("#chart-training .panel", "(panels) => panels.map((p) => p.dataset.namespace)")
    assert shown == wanted
    # The exploration diagnostics are in the explore/ and plan/ panels.
    traces = page.evaluate("""() => Object.fromEntries([...document.querySelectorAll('#chart-training .panel')].map((p) =>
        [p.dataset.namespace, p.querySelector('.chart').data.map((t) => t.name)]))""")
    assert {"explore/grasp_hold", "explore/grasp_pinch"} <= names, "every trajectory logs its hold and its pinch"
    for diagnostic in ("explore/predicted_change_sum", "explore/grasp_hold", "explore/grasp_pinch",
                       "explore/target_motion", "explore/contact_steps", "explore/reset_miss", "explore/others_moved"):
        if diagnostic in names:
            assert f"{diagnostic.split('/')[1]} · #{run_id} alan" in traces["explore/"], traces["explore/"]
    spreads = sorted(name for name in names if name.startswith("plan/spread_"))
    assert spreads and all(f"{name.split('/')[1]} · #{run_id} alan" in traces["plan/"] for name in spreads)
    # Log scale exactly where a panel's values are positive and span more than two decades.
    for namespace, log in page.evaluate("""() => [...document.querySelectorAll('#chart-training .panel')].map((p) =>
        [p.dataset.namespace, p.querySelector('.chart').layout.yaxis.type === 'log'])"""):
        values = page.evaluate(f"""() => document.querySelector('#chart-training .panel[data-namespace="{namespace}"] .chart')
            .data.flatMap((t) => t.y).filter((v) => v !== null)""")
        assert log == (min(values) > 0 and max(values) / min(values) > 100), (namespace, log)
    # The metric picker: unticking a loss drops its line.
    before = int(page.get_attribute("#chart-training .panel[data-namespace='loss/']", "data-traces"))
    page.click("#chart-training .panel[data-namespace='loss/'] summary")
    page.uncheck("#chart-training .panel[data-namespace='loss/'] .picker-list input[value='loss/kl']")
    page.wait_for_function(
        f"document.querySelector('#chart-training .panel[data-namespace=\"loss/\"]').dataset.traces === '{before - 1}'")
    page.click("#chart-training .panel[data-namespace='loss/'] summary")
    # One colour per run in every chart: the run's lines in the change chart and the training panels agree,
    # a shade of its method's colour (two alan runs exist, so not the method's colour itself).
    colours = page.evaluate("""() => [...new Set([document.getElementById('chart-change'),
        ...document.querySelectorAll('#chart-training .chart')].flatMap((c) => c.data.map((t) => t.line.color)))]""")
    assert len(colours) == 1 and colours[0].startswith("hsl(6, "), colours

    # The successes chart: the mean over seeds with its bootstrap band, named as such; seeds on demand.
    page.wait_for_function("document.getElementById('chart-successes').data?.length >= 2")
    assert page.evaluate("document.getElementById('chart-successes').data[0].text").endswith(
        "90 % bootstrap band: seeds resampled with replacement 1000 times")
    assert "resampled with replacement 1000 times" in page.text_content("#band-note")
    names_shown = page.evaluate("document.getElementById('chart-successes').data.map((t) => t.name)")
    assert names_shown == ["alan (1 seed, no band) band", "alan (1 seed, no band)"], names_shown
    page.check("#explore-per-seed")
    page.wait_for_function("document.getElementById('chart-successes').data.length === 3")
    save_screenshot(page, "exploration", full_page=True)


def test_read_two_methods_paired_by_seed(lab, page, explored):
    """A random run of the explored run's seed, its trajectories the explored run's with only the first explored one a
    success: the exploration page's paired table compares them seed by seed over the explored trajectories."""
    import dataclasses

    from core.reproduce.stats import sign_flip_p
    from storage import crud
    from storage.db import session_factory

    engine, store, run_id, _env, _data_dir = explored
    stored = [store.load(run_id, index) for index in range(store.count(run_id))]
    explored_ones = [trajectory for trajectory in stored if trajectory.phase == "explore"]
    assert explored_ones, "the smoke run explored"
    with session_factory(engine)() as session:
        seed = crud.get_run(session, run_id).seed
        other = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="smoke",
                                seed=seed, config={}).id
        crud.update_run(session, other, status="finished")
    first = True
    for index, trajectory in enumerate(stored):
        if trajectory.phase == "explore":
            trajectory = dataclasses.replace(trajectory, events={**trajectory.events, "success": first})
            first = False
        store.append(other, index, trajectory)
    alan = sum(bool(trajectory.events.get("success")) for trajectory in explored_ones)
    difference = alan - 1

    page.goto(f"{lab.url}/#explore?runs={run_id},{other}")
    page.select_option("#explore-source", "oracle")
    row = "#paired-table tbody tr[data-pair='smoke/cabinet/alan/random']"
    sign = "+" if difference > 0 else ""
    expected = f"s{seed}: {sign}{difference} ({alan}–1 of {len(explored_ones)})"
    page.wait_for_function(f"document.querySelector({row!r})?.children[4].textContent === {expected!r}")
    cells = page.eval_on_selector_all(f"{row} td", "(cells) => cells.map((cell) => cell.textContent)")
    assert cells[:5] == ["kitchen1/cabinet (smoke)", "alan", "random", "1", expected], cells
    assert cells[5] == f"{difference:.2f}"
    assert cells[6:] == [f"{sign_flip_p([difference]):.3f}", f"{sign_flip_p([-difference]):.3f}"], cells
    # One method alone has nothing to pair.
    page.goto(f"{lab.url}/#explore?runs={run_id}")
    page.wait_for_function("document.querySelector('#paired-table tbody').textContent.includes('share a seed')")
