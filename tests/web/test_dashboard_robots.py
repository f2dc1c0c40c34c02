"""The robots of a sampling fleet's run in a real Chromium: a column on the Runs page and a card on the run's page."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.live import LiveServer
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore
from tests.storage.factories import make_trajectory
from tests.web.live import chromium

pytestmark = pytest.mark.browser


def _stored_runs(data_dir) -> tuple[int, int]:
    """(a fleet's run: five trajectories from robots 0 and 1, a run its own loop sampled), written before the lab starts."""
    data_dir.mkdir(parents=True)
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        fleet = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke")
        plain = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="smoke")
        for run in (fleet, plain):
            crud.update_run(session, run.id, status="finished")
    store, rng = TrajectoryStore(engine), np.random.default_rng(5)
    for index, (robot, version) in enumerate([(0, 0), (1, 0), (0, 2), (1, 3), (1, 4)]):
        record = make_trajectory(rng, steps=4)
        record.info.update(robot=robot, weights_version=version)
        store.append(fleet.id, index, record)
    store.append(plain.id, 0, make_trajectory(rng, steps=4))
    engine.dispose()
    return fleet.id, plain.id


def test_a_fleet_runs_robots_show_in_the_runs_table_and_on_its_page(tmp_path):
    fleet, plain = _stored_runs(tmp_path / "data")
    with LiveServer(tmp_path / "data", viser=False) as lab, chromium() as browser:
        page = browser.new_page(viewport={"width": 1500, "height": 900})
        errors: list[str] = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(lab.url + "/")
        page.fill("#signin-token", lab.token)
        page.click("#signin-submit")
        page.wait_for_selector("#operator:has-text('operator:')")

        page.wait_for_selector(f"#runs-table tr[data-run='{fleet}'] td.robots")
        assert page.text_content(f"#runs-table tr[data-run='{fleet}'] td.robots") == "2"
        assert page.text_content(f"#runs-table tr[data-run='{plain}'] td.robots") == "–"
        assert page.text_content(f"#runs-table tr[data-run='{plain}'] td.operator") == "–", "stored with no operator"
        headers = page.eval_on_selector_all("#runs-table th", "(cells) => cells.map((cell) => cell.textContent)")
        assert "robots" in headers

        page.click(f"#runs-table tr[data-run='{fleet}'] td:nth-child(3)")
        page.wait_for_selector("#run-robots-card:not([hidden]) tr[data-robot='1']")
        rows = page.eval_on_selector_all("#run-robots tbody tr",
                                         "(rows) => rows.map((row) => [...row.cells].map((cell) => cell.textContent))")
        assert rows == [["0", "2", "2"], ["1", "3", "4"]]

        page.goto(lab.url + f"/#run?id={plain}")
        page.wait_for_selector(f"#run-title:has-text('#{plain}')")
        page.wait_for_function("document.getElementById('run-robots-card').hidden === true")
        assert errors == []
