"""``/api/health``, the OpenAPI document, the dashboard mount and the operator identity."""


def test_health_reports_the_lab(client):
    response = client.get("/api/health")
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "ok" and body["database"] == "sqlite"
    assert body["workers"] == 2 and body["live_jobs"] == 0 and body["viser"] == "off"


def test_openapi_documents_every_resource(client):
    paths = client.get("/openapi.json").json()["paths"]
    for path in (
        "/api/runs", "/api/runs/{run_id}/start", "/api/trajectories", "/api/trajectories/{trajectory_id}/frames/{t}.png",
        "/api/trajectories/{trajectory_id}/label", "/api/labels/agreement", "/api/goals", "/api/goals/capture",
        "/api/reach", "/api/metrics/successes", "/api/metrics/reach", "/api/jobs", "/api/jobs/events", "/api/health",
    ):
        assert path in paths, path


def test_me_needs_a_token(client, auth, anonymous):
    assert anonymous.get("/api/operators/me").status_code == 401
    assert anonymous.get("/api/operators/me", headers={"Authorization": "Bearer wrong"}).status_code == 403
    response = client.get("/api/operators/me", headers=auth)
    assert response.status_code == 200 and response.json()["name"] == "operator"


def test_unknown_api_path_is_404(client):
    assert client.get("/api/nothing-here").status_code == 404
