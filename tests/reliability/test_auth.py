"""Auth and exposure: every endpoint but the public ones needs a token, tokens are compared in constant time and never
logged or stored in clear, CORS is off and the bind is loopback by default, traversal paths are 404."""

from __future__ import annotations

import hmac
import http.client
import logging
import re

import pytest
from fastapi.testclient import TestClient

from benchmarks.live import LiveServer
from server.app import create_app
from server.cli import build_parser
from server.settings import Settings
from tests.server.conftest import add_run

MUTATING = ("post", "put", "patch", "delete")
TRAVERSALS = (
    "/../../etc/passwd",
    "/%2e%2e/%2e%2e/etc/passwd",
    "/..%2f..%2fpyproject.toml",
    "/%252e%252e/%252e%252e/pyproject.toml",
    "/js/..%5c..%5cpyproject.toml",
    "/vendor/..%2f..%2fpyproject.toml",
    "/api/trajectories/1/frames/..%2f..%2f..%2fetc%2fpasswd.png",
    "/api/trajectories/1/frames/../../../../etc/passwd",
    "/api/trajectories/1/change/..%2f0.png",
    "/api/trajectories/1/change/0/..%2f..%2foverlay.png",
    "/api/trajectories/%2e%2e/animation.gif",
    "/api/trajectories/%2e%2e/animation.mp4",
    "/api/goals/%2e%2e/image.png",
    "/api/goals/..%2f1/image.png",
)
"""Traversal attempts on the file and frame endpoints and the static dashboard, as sent on the wire."""


@pytest.fixture
def lab_client(tmp_path, monkeypatch):
    monkeypatch.delenv("ALAN_CORS_ORIGINS", raising=False)
    # These tests send many wrong tokens on purpose; the limit on failed attempts has its own tests.
    settings = Settings.from_env(data_dir=tmp_path, viser_enabled=False, workers=1, auth_failure_limit=10_000)
    with TestClient(create_app(settings)) as client:
        add_run(client.app.state.lab, successes=(True, False))
        yield client, settings.token_path.read_text().strip()


PUBLIC = {("get", "/api/health"), ("get", "/api/catalog"), ("delete", "/api/session")}
"""What needs no operator: the health check, the catalogue (the closed sets the public OpenAPI document
lists too) and signing out (it only clears this browser's cookie)."""


def operations_of(client: TestClient, methods: tuple[str, ...]) -> list[tuple[str, str]]:
    spec = client.get("/openapi.json").json()
    return [
        (method, re.sub(r"\{[^}]+\}", "1", path))
        for path, operations in spec["paths"].items()
        for method in operations
        if method in methods and (method, path) not in PUBLIC
    ]


def mutating_operations(client: TestClient) -> list[tuple[str, str]]:
    return operations_of(client, MUTATING)


def test_every_mutating_endpoint_refuses_a_missing_or_wrong_token(lab_client):
    client, token = lab_client
    operations = mutating_operations(client)
    assert len(operations) >= 10, operations
    auth = {"Authorization": f"Bearer {token}"}
    runs_before = client.get("/api/runs", headers=auth).json()
    assert isinstance(runs_before, list) and runs_before
    for method, path in operations:
        for headers, refused in (({}, 401), ({"Authorization": "Bearer " + "x" * len(token)}, 403),
                                 ({"Authorization": f"Bearer {token[:-1]}"}, 403),
                                 ({"Authorization": f"Basic {token}"}, 401), ({"Authorization": "Bearer "}, 401)):
            response = client.request(method, path, headers=headers, json={})
            assert response.status_code == refused, (method, path, headers, response.status_code, response.text)
    assert client.get("/api/runs", headers=auth).json() == runs_before


def test_every_read_endpoint_refuses_a_missing_or_wrong_token(lab_client):
    client, token = lab_client
    operations = operations_of(client, ("get",))
    assert len(operations) >= 15, operations
    for method, path in operations:
        for headers, refused in (({}, 401), ({"Authorization": "Bearer " + "x" * len(token)}, 403),
                                 ({"Authorization": f"Basic {token}"}, 401)):
            response = client.request(method, path, headers=headers)
            assert response.status_code == refused, (method, path, headers, response.status_code, response.text)
    for method, path in sorted(PUBLIC):
        assert client.request(method, path).status_code < 300, (method, path)


def test_tokens_are_compared_in_constant_time_on_hashes(lab_client, monkeypatch):
    client, token = lab_client
    compared = []

    def compare_digest(first, second):
        compared.append((first, second))
        return real(first, second)

    real = hmac.compare_digest
    monkeypatch.setattr(hmac, "compare_digest", compare_digest)
    assert client.get("/api/operators/me", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    assert len(compared) == 1 and compared[0][0] == compared[0][1]
    assert token not in compared[0], "the raw token reached the comparison, not its hash"


def test_tokens_are_never_logged_or_stored_in_clear(lab_client, caplog, tmp_path):
    client, token = lab_client
    wrong = "y" * len(token)
    with caplog.at_level(logging.DEBUG):
        for header in (f"Bearer {token}", f"Bearer {wrong}", "Bearer "):
            client.get("/api/operators/me", headers={"Authorization": header})
            client.put("/api/trajectories/1/label", headers={"Authorization": header}, json={"success": True})
            client.post("/api/runs", headers={"Authorization": header}, json={"kitchen": "nowhere"})
    assert caplog.records, "nothing was logged, so the check below checks nothing"
    assert token not in caplog.text and wrong not in caplog.text
    for path in tmp_path.glob("alan.db*"):
        assert token.encode() not in path.read_bytes(), f"the token is stored in clear in {path.name}"


def test_cors_is_off_by_default(lab_client):
    client, token = lab_client
    preflight = client.options(
        "/api/runs",
        headers={"Origin": "http://evil.example", "Access-Control-Request-Method": "POST",
                 "Access-Control-Request-Headers": "authorization"},
    )
    assert "access-control-allow-origin" not in preflight.headers, preflight.headers
    simple = client.get("/api/health", headers={"Origin": "http://evil.example"})
    assert simple.status_code == 200 and "access-control-allow-origin" not in simple.headers


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    server = LiveServer(tmp_path_factory.mktemp("auth") / "lab").start()
    yield server
    server.stop()


def test_the_default_bind_is_loopback(live, monkeypatch):
    monkeypatch.delenv("ALAN_HOST", raising=False)
    assert Settings.from_env().host == "127.0.0.1"
    assert build_parser().parse_args(["serve"]).host is None, "serve falls back to the settings' host"
    assert live.listening_addresses() == {"127.0.0.1"}


def raw_get(server: LiveServer, path: str) -> tuple[int, bytes]:
    """A GET with the path exactly as given: http.client neither normalises nor re-encodes it."""
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    try:
        connection.putrequest("GET", path, skip_accept_encoding=True)
        connection.putheader("Authorization", f"Bearer {server.token}")
        connection.endheaders()
        response = connection.getresponse()
        return response.status, response.read()
    finally:
        connection.close()


def test_path_traversal_on_file_and_frame_endpoints_is_404(live):
    assert raw_get(live, "/index.html")[0] == 200
    for path in TRAVERSALS:
        status, body = raw_get(live, path)
        assert status == 404, (path, status, body[:200])
        assert b"root:" not in body and b"[project]" not in body, path


def test_the_live_server_never_logs_a_token(live):
    wrong = "z" * len(live.token)
    for header in (f"Bearer {live.token}", f"Bearer {wrong}"):
        live.client.get("/operators/me", headers={"Authorization": header})
        live.client.put("/trajectories/1/label", headers={"Authorization": header}, json={"success": True})
    log = live.log()
    # The first token is printed once, on first start, to the terminal that started the lab (by design).
    announce = log.index("ALAN Lab: first operator token")
    assert log.count(live.token) == 1 and announce < log.index(live.token) < announce + 300
    assert wrong not in log
