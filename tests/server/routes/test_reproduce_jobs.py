"""A reproduction is started from the dashboard's API (POST /api/jobs {"kind": "reproduce", ...}); bad parameters get a 422."""

from __future__ import annotations


def refused_at(response) -> list[list]:
    """Where the typed parameters (``ReproduceParams``, a closed object) refused the body."""
    assert response.status_code == 422, response.text
    return [error["loc"] for error in response.json()["detail"]]


def test_reproduce_job_parameters_are_checked_before_a_job_is_queued(client, auth):
    params = "body", "reproduce", "params"
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"preset": "smoke", "targets": ["sink"]}},
                           headers=auth)
    assert refused_at(response) == [[*params, "targets", 0]] and "cabinet" in response.text
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"name": "../../etc"}}, headers=auth)
    assert refused_at(response) == [[*params, "name"]]
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"out": "/etc"}}, headers=auth)
    assert refused_at(response) == [[*params, "out"]]
    assert client.get("/api/jobs", headers=auth).json() == [], "nothing was queued"
