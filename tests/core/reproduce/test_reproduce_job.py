"""A reproduction can be started from the dashboard's API: POST /api/jobs {"kind": "reproduce", "params": ...}."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings


@pytest.fixture
def client(tmp_path, monkeypatch):
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    monkeypatch.delenv("ALAN_DB_URL", raising=False)
    settings = Settings(data_dir=tmp_path, viser_enabled=False, workers=1, heartbeat_seconds=0.2)
    with TestClient(create_app(settings)) as client:
        client.headers["Authorization"] = f"Bearer {settings.token_path.read_text().strip()}"
        yield client


def test_reproduce_job_is_accepted_and_fails_with_the_reason_on_bad_parameters(client):
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"preset": "smoke", "targets": ["sink"]}})
    assert response.status_code == 202, response.text
    job_id = response.json()["id"]
    assert response.json()["kind"] == "reproduce"
    client.app.state.lab.jobs.wait(job_id, timeout=60)
    job = client.get(f"/api/jobs/{job_id}").json()
    assert job["status"] == "failed" and "unknown target 'sink'" in job["error"], job
    bad_name = client.post("/api/jobs", json={"kind": "reproduce", "params": {"name": "../../etc"}}).json()["id"]
    client.app.state.lab.jobs.wait(bad_name, timeout=60)
    assert "must match" in client.get(f"/api/jobs/{bad_name}").json()["error"]
