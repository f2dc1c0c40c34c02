"""A reproduction is started from the dashboard's API (POST /api/jobs {"kind": "reproduce", ...}); bad parameters get a 422."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings


@pytest.fixture
def client(tmp_path, monkeypatch):
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    settings = Settings(data_dir=tmp_path, viser_enabled=False, workers=1, heartbeat_seconds=0.2)
    with TestClient(create_app(settings)) as client:
        client.headers["Authorization"] = f"Bearer {settings.token_path.read_text().strip()}"
        yield client


def test_reproduce_job_parameters_are_checked_before_a_job_is_queued(client):
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"preset": "smoke", "targets": ["sink"]}})
    assert response.status_code == 422 and "unknown target 'sink'" in response.json()["detail"], response.text
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"name": "../../etc"}})
    assert response.status_code == 422 and "must match" in response.json()["detail"], response.text
    response = client.post("/api/jobs", json={"kind": "reproduce", "params": {"out": "/etc"}})
    assert response.status_code == 422 and "unknown reproduce parameters ['out']" in response.json()["detail"]
    assert client.get("/api/jobs").json() == [], "nothing was queued"
