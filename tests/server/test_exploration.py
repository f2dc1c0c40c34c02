"""Real exploration through the API: a smoke run watched on the event stream, stop and resume, restart recovery."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from server.auth import FIRST_OPERATOR
from tests.server.conftest import lab_client

from .conftest import read_events

pytestmark = pytest.mark.slow


def create_run(client, auth, **extra) -> dict:
    body = {"kitchen": "kitchen1", "target": "cabinet", "method": "alan", "preset": "smoke", **extra}
    response = client.post("/api/runs", json=body, headers=auth)
    assert response.status_code == 201, response.text
    (run,) = response.json()
    return run


def stored_one(kind: str, data: dict) -> bool:
    return kind == "progress" and data.get("kind") == "trajectory"


def test_a_smoke_exploration_end_to_end(explorable, auth):
    with lab_client(explorable) as client:
        run = create_run(client, auth, start=False)
        assert run["status"] == "queued" and run["total_trajectories"] == 4 and run["job_id"] is None
        started = client.post(f"/api/runs/{run['id']}/start", headers=auth)
        assert started.status_code == 202 and started.json()["kind"] == "explore"
        assert run["operator"] == started.json()["operator"] == FIRST_OPERATOR
        run["job_id"] = started.json()["id"]
        assert client.post(f"/api/runs/{run['id']}/start", headers=auth).status_code == 409
        events = read_events(client, auth, run["job_id"])

        done = [data["done"] for kind, data in events if stored_one(kind, data)]
        assert done == [1, 2, 3, 4]
        assert all(data["run_id"] == run["id"] for _, data in events)
        fractions = [data["fraction"] for kind, data in events if stored_one(kind, data)]
        assert fractions == [0.25, 0.5, 0.75, 1.0]
        assert events[-1] == ("job", {"job_id": run["job_id"], "kind": "explore", "run_id": run["id"],
                                      "status": "finished", "error": None})

        finished = client.get(f"/api/runs/{run['id']}").json()
        assert finished["status"] == "finished" and finished["progress"] == 1.0
        assert finished["trajectory_count"] == 4 and finished["finished_at"] is not None
        job = client.get(f"/api/jobs/{run['job_id']}").json()
        assert job["status"] == "finished" and job["result"]["stored"] == 4

        page = client.get("/api/trajectories", params={"run_id": run["id"]}).json()
        assert page["total"] == 4 and [t["index"] for t in page["items"]] == [0, 1, 2, 3]
        assert [t["phase"] for t in page["items"]] == ["random", "random", "explore", "explore"]
        frame = client.get(f"/api/trajectories/{page['items'][2]['id']}/frames/0.png")
        assert frame.status_code == 200
        size = finished["config"]["env"]["image_size"]
        assert np.asarray(Image.open(io.BytesIO(frame.content))).shape == (size, size, 3)

        curves = client.get(f"/api/metrics/runs/{run['id']}", params={"prefix": "loss/"}).json()
        assert curves and all(point["name"].startswith("loss/") for point in curves)
        successes = client.get("/api/metrics/successes", params={"run_id": run["id"]}).json()
        assert len(successes["runs"][0]["cumulative"]) == 4

        # Goal reaching with the run's data: one retrieved trajectory, executed once.
        image = io.BytesIO()
        Image.fromarray(np.asarray(Image.open(io.BytesIO(frame.content)))).save(image, format="PNG")
        files = {"file": ("goal.png", image.getvalue(), "image/png")}
        goal = client.post("/api/goals", files=files, data={"kitchen": "kitchen1", "target": "cabinet"}, headers=auth)
        assert goal.status_code == 201
        body = {"goal_id": goal.json()["id"], "run_ids": [run["id"]], "top_trajectories": 1, "executions": 1,
                "features": "world_model"}
        started = client.post("/api/reach", json=body, headers=auth)
        assert started.status_code == 202, started.text
        (reach_job,) = started.json()["job_ids"]
        events = read_events(client, auth, reach_job)
        assert events[-1][1]["status"] == "finished", events[-1]
        # The goal, the reach job and the run that holds the trials are the operator's.
        reached = client.get(f"/api/jobs/{reach_job}").json()
        companion = client.get(f"/api/runs/{reached['result']['reach_run_id']}").json()
        assert goal.json()["operator"] == reached["operator"] == companion["operator"] == FIRST_OPERATOR
        (trial,) = client.get("/api/reach", params={"goal_id": goal.json()["id"]}).json()
        assert trial["run_id"] == run["id"] and trial["trajectory_id"] is not None
        assert trial["oracle_success"] is None, "an uploaded goal is judged by operators"


def test_stop_then_resume_continues_without_duplicates(explorable, auth):
    with lab_client(explorable) as client:
        run = create_run(client, auth, trajectories=6)
        read_events(client, auth, run["job_id"], until=stored_one)
        stopped = client.post(f"/api/runs/{run['id']}/stop", headers=auth)
        assert stopped.status_code == 202
        events = read_events(client, auth, run["job_id"])
        assert events[-1][1]["status"] == "stopped"
        after_stop = client.get(f"/api/runs/{run['id']}").json()
        assert after_stop["status"] == "stopped" and 1 <= after_stop["trajectory_count"] < 6
        assert client.post(f"/api/runs/{run['id']}/stop", headers=auth).status_code == 409
        assert client.post(f"/api/runs/{run['id']}/start", headers=auth).status_code == 409

        resumed = client.post(f"/api/runs/{run['id']}/resume", headers=auth)
        assert resumed.status_code == 202 and resumed.json()["kind"] == "explore"
        events = read_events(client, auth, resumed.json()["id"])
        assert events[-1][1]["status"] == "finished"
        start = next(data for kind, data in events if kind == "progress" and data.get("kind") == "start")
        assert start["resumed"] and start["done"] == after_stop["trajectory_count"]
        page = client.get("/api/trajectories", params={"run_id": run["id"]}).json()
        assert [t["index"] for t in page["items"]] == list(range(6))


def test_a_restart_interrupts_the_run_and_resume_finishes_it(explorable, auth):
    with lab_client(explorable) as client:
        run = create_run(client, auth, trajectories=6)
        read_events(client, auth, run["job_id"], until=stored_one)
    # The lifespan's shutdown stopped the job at a safe point; the next server finds it interrupted.
    with lab_client(explorable) as client:
        interrupted = client.get(f"/api/runs/{run['id']}").json()
        assert interrupted["status"] == "interrupted"
        assert client.get(f"/api/jobs/{run['job_id']}").json()["status"] == "interrupted"
        resumed = client.post(f"/api/runs/{run['id']}/resume", headers=auth)
        assert resumed.status_code == 202
        events = read_events(client, auth, resumed.json()["id"])
        assert events[-1][1]["status"] == "finished"
        finished = client.get(f"/api/runs/{run['id']}").json()
        assert finished["status"] == "finished" and finished["trajectory_count"] == 6


def test_a_segmenter_job_loads_the_lab_segmenter(explorable, auth):
    with lab_client(explorable) as client:
        started = client.post("/api/jobs", json={"kind": "segmenter"}, headers=auth)
        assert started.status_code == 202 and started.json()["kind"] == "segmenter"
        events = read_events(client, auth, started.json()["id"])
        assert events[-1][1]["status"] == "finished"
        job = client.get(f"/api/jobs/{started.json()['id']}").json()
        assert job["result"]["parameters"] > 0 and job["result"]["data_dir"] == str(explorable.data_dir)
