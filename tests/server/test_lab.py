"""Two labs in one process, each on its own data directory and database, never touch each other."""

from __future__ import annotations

import os

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.auth import add_operator
from server.settings import Settings
from storage import crud

from .conftest import WAIT

pytestmark = pytest.mark.slow


def lab_settings(data_dir) -> Settings:
    return Settings(data_dir=data_dir, viser_enabled=False, workers=1, heartbeat_seconds=0.2)


def test_two_labs_side_by_side_keep_to_their_own_data(tmp_path, install_segmenter):
    environment = dict(os.environ)
    first, second = lab_settings(tmp_path / "first"), lab_settings(tmp_path / "second")
    for settings in (first, second):
        install_segmenter(settings.data_dir)
    with TestClient(create_app(first)) as one, TestClient(create_app(second)) as two:
        labs = {"first": one.app.state.lab, "second": two.app.state.lab}
        with labs["first"].sessions() as session:
            add_operator(session, "alice")
        with labs["second"].sessions() as session:
            add_operator(session, "bob")
            # A run that never starts, so that the two labs' explored runs have different ids.
            crud.create_run(session, kitchen="kitchen1", target="knife", method="random", preset="smoke", seed=0)
        body = {"kitchen": "kitchen1", "target": "cabinet", "method": "random", "preset": "smoke", "trajectories": 2}
        jobs = {}
        for name, client, settings in (("first", one, first), ("second", two, second)):
            auth = {"Authorization": f"Bearer {settings.token_path.read_text().strip()}"}
            response = client.post("/api/runs", json=body, headers=auth)
            assert response.status_code == 201, response.text
            (run,) = response.json()
            jobs[name] = (run["id"], run["job_id"])
        for name, (_, job_id) in jobs.items():
            labs[name].jobs.wait(job_id, timeout=WAIT * 5)

        assert jobs["first"][0] == 1 and jobs["second"][0] == 2
        for name, operator, settings in (("first", "alice", first), ("second", "bob", second)):
            lab, (run_id, _) = labs[name], jobs[name]
            assert lab.engine.url.render_as_string() == f"sqlite:///{settings.data_dir / 'alan.db'}"
            with lab.read_sessions() as session:
                assert {row.name for row in crud.list_operators(session)} == {"operator", operator}
                explored = [run for run in crud.list_runs(session) if run.target == "cabinet"]
                assert [(run.id, run.status.value) for run in explored] == [(run_id, "finished")]
            assert lab.store.count(run_id) == 2
            assert sorted(path.name for path in (settings.data_dir / "runs").iterdir()) == [str(run_id)]
            assert (settings.data_dir / "runs" / str(run_id) / "checkpoint.pt").exists()
    assert dict(os.environ) == environment, "opening a lab changes nothing in the process environment"
