"""The Runs page's export button in a real Chromium: select runs, export, watch the progress, download the tar."""

from __future__ import annotations

import json
import tarfile

import numpy as np
import pytest

from benchmarks.live import LiveServer
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore
from tests.storage.factories import make_trajectory
from tests.web.live import chromium

pytestmark = pytest.mark.browser


def _stored_run(data_dir) -> int:
    """A finished run with three stored trajectories, written before the lab starts."""
    data_dir.mkdir(parents=True)
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        run = crud.create_run(session, kitchen="kitchen2", target="shelf", method="random", preset="smoke")
        crud.update_run(session, run.id, status="finished")
    store, rng = TrajectoryStore(engine), np.random.default_rng(3)
    for index in range(3):
        record = make_trajectory(rng, steps=4)
        record.proprio = rng.normal(size=(5, 15)).astype(np.float32)
        store.append(run.id, index, record)
    engine.dispose()
    return run.id


def test_the_export_button_produces_a_downloadable_dataset(tmp_path):
    run_id = _stored_run(tmp_path / "data")
    with LiveServer(tmp_path / "data", viser=False) as lab, chromium() as browser:
        page = browser.new_page(viewport={"width": 1400, "height": 900}, accept_downloads=True)
        errors: list[str] = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(lab.url + "/")
        page.fill("#signin-token", lab.token)
        page.click("#signin-submit")
        page.wait_for_selector("#operator:has-text('operator:')")

        page.click("#export")  # nothing selected yet: a hint, no job
        page.wait_for_selector("#toast:has-text('Select the runs to export first.')")
        page.check(f"#runs-table tr[data-run='{run_id}'] input[type=checkbox]")
        page.click("#export")
        link = page.wait_for_selector("#export-download:not([hidden])", timeout=120_000)
        assert page.eval_on_selector("#export-progress", "bar => bar.value") == 1
        assert "3 episodes, 15 frames" in page.text_content("#export-message")
        with page.expect_download() as waiting:
            link.click()
        path = tmp_path / "download.tar"
        waiting.value.save_as(path)
        assert waiting.value.suggested_filename == f"alan-runs-{run_id}.tar"
        assert errors == []
    with tarfile.open(path) as tar:
        names = tar.getnames()
        info = json.load(tar.extractfile(f"alan-runs-{run_id}/meta/info.json"))
    assert f"alan-runs-{run_id}/data/chunk-000/file-000.parquet" in names
    assert (info["codebase_version"], info["total_episodes"], info["total_frames"]) == ("v3.0", 3, 15)
