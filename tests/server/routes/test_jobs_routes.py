"""``/api/jobs``: list, get, start a segmenter job's validation, cancel, and the event stream."""

from __future__ import annotations

from storage.models import Status

from ..conftest import WAIT, read_events


def test_list_and_get_jobs(client, lab, gate):
    first = lab.jobs.submit(gate.name, {"n": 1})
    gate.release.set()
    lab.jobs.wait(first, timeout=WAIT)
    listed = client.get("/api/jobs").json()
    assert [job["id"] for job in listed] == [first]
    assert listed[0]["status"] == "finished" and listed[0]["kind"] == gate.name
    assert client.get("/api/jobs", params={"status": "running"}).json() == []
    assert client.get("/api/jobs", params={"kind": gate.name}).json()[0]["id"] == first
    body = client.get(f"/api/jobs/{first}").json()
    assert body["result"] == {"answer": 42, "params": {"n": 1}} and body["progress"] == 1.0


def test_job_errors(client, auth, anonymous):
    assert client.get("/api/jobs/999").status_code == 404
    assert client.get("/api/jobs", params={"status": "bogus"}).status_code == 422
    assert client.post("/api/jobs/999/cancel", headers=auth).status_code == 404
    assert anonymous.post("/api/jobs", json={"kind": "segmenter"}).status_code == 401
    assert client.post("/api/jobs", json={"kind": "explore"}, headers=auth).status_code == 422
    refused = client.post("/api/jobs", json={"kind": "segmenter", "params": {"epochs": 3}}, headers=auth)
    assert refused.status_code == 422  # the segmenter's parameters are an empty, closed object
    assert [error["loc"] for error in refused.json()["detail"]] == [["body", "segmenter", "params", "epochs"]]
    bad_reproduction = {"kind": "reproduce", "params": {"preset": "smoke", "name": "../../etc"}}
    assert client.post("/api/jobs", json=bad_reproduction, headers=auth).status_code == 422
    assert client.post("/api/jobs", json={"kind": "reproduce", "params": {"colour": 1}}, headers=auth).status_code == 422
    # A reproduction on Ray needs the lab to name a cluster; this one names none.
    on_ray = client.post("/api/jobs", json={"kind": "reproduce", "params": {"preset": "smoke", "ray": True}}, headers=auth)
    assert on_ray.status_code == 422 and "ALAN_RAY_ADDRESS" in on_ray.json()["detail"]
    assert client.get("/api/jobs").json() == []
    assert anonymous.get("/api/jobs/events").status_code == 401
    assert client.get("/api/jobs/events", params={"job_id": 999}, headers=auth).status_code == 404


def test_cancel_route(client, lab, auth, gate, anonymous):
    job_id = lab.jobs.submit(gate.name, {})
    assert gate.started.acquire(timeout=WAIT)
    assert anonymous.post(f"/api/jobs/{job_id}/cancel").status_code == 401
    response = client.post(f"/api/jobs/{job_id}/cancel", headers=auth)
    assert response.status_code == 202 and response.json()["id"] == job_id
    lab.jobs.wait(job_id, timeout=WAIT)
    assert client.get(f"/api/jobs/{job_id}").json()["status"] == Status.STOPPED.value
    again = client.post(f"/api/jobs/{job_id}/cancel", headers=auth)
    assert again.status_code == 409 and "stopped" in again.json()["detail"]


def test_event_stream_follows_a_job_to_its_end(client, lab, auth, gate):
    job_id = lab.jobs.submit(gate.name, {})
    gate.release.set()
    events = read_events(client, auth, job_id)
    kinds = [(kind, data.get("status") or data.get("kind")) for kind, data in events]
    assert kinds[-1] == ("job", "finished")
    progress = [data for kind, data in events if kind == "progress"]
    assert [p["fraction"] for p in progress] == [0.5, 1.0]
    assert all(data["job_id"] == job_id for _, data in events)


def test_event_stream_of_an_ended_job_closes_at_once(client, lab, auth, gate):
    job_id = lab.jobs.submit(gate.name, {})
    gate.release.set()
    lab.jobs.wait(job_id, timeout=WAIT)
    events = read_events(client, auth, job_id)
    assert events[-1] == ("job", {"job_id": job_id, "kind": gate.name, "run_id": None, "status": "finished",
                                  "error": None})
