"""Who did what: runs, goals and jobs made through the API record the operator whose token made them."""

from __future__ import annotations

import numpy as np
import pytest

from server.auth import FIRST_OPERATOR
from server.jobs import JOB_KINDS
from storage import crud
from storage.models import Goal, Job, Run

from ..conftest import WAIT
from .test_goals import encoded, upload

BODY = {"kitchen": "kitchen1", "target": "cabinet", "preset": "smoke", "start": False}


@pytest.fixture
def bea(lab) -> dict[str, str]:
    """A second operator's credentials, so that attribution cannot be read off the lab's only operator."""
    with lab.sessions() as session:
        _, token = crud.create_operator(session, "bea")
    return {"Authorization": f"Bearer {token}"}


def test_runs_and_goals_record_who_made_them(client, lab, auth, bea):
    mine = client.post("/api/runs", json={**BODY, "method": "alan"}, headers=auth).json()
    hers = client.post("/api/runs", json={**BODY, "methods": ["lexa", "random"]}, headers=bea).json()
    assert [run["operator"] for run in mine + hers] == [FIRST_OPERATOR, "bea", "bea"]
    assert client.get(f"/api/runs/{hers[0]['id']}").json()["operator"] == "bea"
    assert {run["id"]: run["operator"] for run in client.get("/api/runs").json()} == {
        run["id"]: run["operator"] for run in mine + hers}

    goal = upload(client, bea, encoded(np.zeros((32, 32, 3), dtype=np.uint8)))
    assert goal.status_code == 201 and goal.json()["operator"] == "bea"
    assert client.get(f"/api/goals/{goal.json()['id']}").json()["operator"] == "bea"
    with lab.read_sessions() as session:
        assert session.get_one(Run, hers[1]["id"]).operator == "bea"
        assert session.get_one(Goal, goal.json()["id"]).operator == "bea"


def test_rows_made_without_an_operator_say_so(client, lab):
    # The command line (alan explore, alan reach --goal FILE) stores rows with no operator.
    with lab.sessions() as session:
        run = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke")
        goal = crud.create_goal(session, kitchen="kitchen1", target="cabinet", source="uploaded", image_png=b"")
    assert client.get(f"/api/runs/{run.id}").json()["operator"] is None
    assert client.get(f"/api/goals/{goal.id}").json()["operator"] is None


def test_start_and_resume_jobs_are_attributed_to_whoever_asked(client, lab, auth, bea, run_gate, monkeypatch):
    # The exploration job is a gate here: the route, the job manager and the ledger are the real ones.
    monkeypatch.setitem(JOB_KINDS, "explore", run_gate.kind)
    (run,) = client.post("/api/runs", json={**BODY, "method": "alan"}, headers=auth).json()
    started = client.post(f"/api/runs/{run['id']}/start", headers=bea)
    assert started.status_code == 202 and started.json()["operator"] == "bea"
    assert run_gate.started.acquire(timeout=WAIT)
    assert client.post(f"/api/runs/{run['id']}/stop", headers=auth).status_code == 202
    lab.jobs.wait(started.json()["id"], timeout=WAIT)
    resumed = client.post(f"/api/runs/{run['id']}/resume", headers=auth)
    assert resumed.status_code == 202 and resumed.json()["operator"] == FIRST_OPERATOR
    run_gate.release.set()
    lab.jobs.wait(resumed.json()["id"], timeout=WAIT)
    jobs = {job["id"]: job["operator"] for job in client.get("/api/jobs").json()}
    assert jobs == {started.json()["id"]: "bea", resumed.json()["id"]: FIRST_OPERATOR}
    with lab.read_sessions() as session:
        assert session.get_one(Job, started.json()["id"]).operator == "bea"
        assert session.get_one(Run, run["id"]).operator == FIRST_OPERATOR, "the run stays its creator's"


def test_a_job_the_lab_submits_itself_has_no_operator(client, lab, gate):
    job_id = lab.jobs.submit(gate.name, {})
    gate.release.set()
    lab.jobs.wait(job_id, timeout=WAIT)
    assert client.get(f"/api/jobs/{job_id}").json()["operator"] is None
