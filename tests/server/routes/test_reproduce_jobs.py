"""A reproduction is started from the dashboard's API (POST /api/jobs {"kind": "reproduce", ...}); bad parameters get a 422."""

from __future__ import annotations


def test_reproduce_job_parameters_are_checked_before_a_job_is_queued(client, auth):
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"preset": "smoke", "targets": ["sink"]}},
                           headers=auth)
    assert response.status_code == 422 and "unknown target 'sink'" in response.json()["detail"], response.text
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"name": "../../etc"}}, headers=auth)
    assert response.status_code == 422 and "must match" in response.json()["detail"], response.text
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"out": "/etc"}}, headers=auth)
    assert response.status_code == 422 and "unknown reproduce parameters ['out']" in response.json()["detail"]
    assert client.get("/api/jobs", headers=auth).json() == [], "nothing was queued"
