"""The app factory: settings from the environment, CORS off unless asked, unexpected errors, event replay."""

from __future__ import annotations

import json
import logging
from dataclasses import replace
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.events import EventBus
from server.settings import Settings


def test_settings_from_the_environment(monkeypatch, tmp_path):
    for name, value in {
        "ALAN_DATA": str(tmp_path), "ALAN_DB_URL": "postgresql://lab@db/alan", "ALAN_HOST": "0.0.0.0",
        "ALAN_PORT": "9000", "ALAN_VISER_PORT": "9001", "ALAN_WORKERS": "3",
        "ALAN_CORS_ORIGINS": "http://a.example, http://b.example", "ALAN_VISER": "0",
    }.items():
        monkeypatch.setenv(name, value)
    settings = Settings.from_env(port=9100)
    assert settings.data_dir == tmp_path and settings.db_url == "postgresql://lab@db/alan"
    assert settings.database_url == "postgresql://lab@db/alan"
    assert (settings.host, settings.port, settings.viser_port, settings.workers) == ("0.0.0.0", 9100, 9001, 3)
    assert settings.cors_origins == ("http://a.example", "http://b.example") and not settings.viser_enabled
    assert settings.token_path == tmp_path / "operator-token"
    monkeypatch.setenv("ALAN_PORT", "eighty")
    with pytest.raises(ValueError, match="ALAN_PORT must be an integer"):
        Settings.from_env()


def test_defaults_bind_localhost_without_cors(monkeypatch):
    for name in ("ALAN_DATA", "ALAN_HOST", "ALAN_PORT", "ALAN_CORS_ORIGINS", "ALAN_WORKERS", "ALAN_DB_URL"):
        monkeypatch.delenv(name, raising=False)
    settings = Settings.from_env()
    assert (settings.host, settings.port, settings.viser_port, settings.workers) == ("127.0.0.1", 8000, 8080, 2)
    assert settings.cors_origins == () and settings.data_dir == Path("data").resolve()
    assert settings.database_url == f"sqlite:///{Path('data').resolve() / 'alan.db'}"


def test_cors_only_when_configured(client, settings):
    origin = {"Origin": "http://elsewhere.example"}
    assert "access-control-allow-origin" not in client.get("/api/health", headers=origin).headers
    with TestClient(create_app(replace(settings, cors_origins=("http://elsewhere.example",)))) as allowed:
        headers = allowed.get("/api/health", headers=origin).headers
        assert headers["access-control-allow-origin"] == "http://elsewhere.example"


def test_an_unexpected_error_is_a_logged_500_with_a_message(settings, caplog):
    app = create_app(settings)

    def broken() -> None:
        raise RuntimeError("a bug, not the client's fault")

    app.add_api_route("/api/broken", broken)
    app.router.routes.insert(0, app.router.routes.pop())  # ahead of the dashboard mounted at "/"
    with TestClient(app, raise_server_exceptions=False) as client, caplog.at_level(logging.ERROR, "alan.server"):
        response = client.get("/api/broken")
    assert response.status_code == 500
    assert response.json() == {"detail": "internal error: RuntimeError"}
    assert "unexpected error on GET /api/broken" in caplog.text


def test_the_first_token_is_made_once(settings):
    with TestClient(create_app(settings)):
        first = settings.token_path.read_text()
    assert oct(settings.token_path.stat().st_mode & 0o777) == "0o600"
    with TestClient(create_app(settings)):
        assert settings.token_path.read_text() == first


def test_reconnecting_with_last_event_id_replays_what_was_missed(client, lab, auth, gate):
    seen = lab.bus.publish("job", {"job_id": 0, "status": "noise"}).id
    job_id = lab.jobs.submit(gate.name, {})
    gate.release.set()
    lab.jobs.wait(job_id, timeout=60)
    headers = {**auth, "Last-Event-ID": str(seen)}
    with client.stream("GET", "/api/jobs/events", params={"job_id": job_id}, headers=headers) as response:
        ids = [int(line.split(":", 1)[1]) for line in response.iter_lines() if line.startswith("id:")]
    replayed = [event for event in lab.bus.recent() if event.id > seen and event.data.get("job_id") == job_id]
    assert ids == [event.id for event in replayed] and len(ids) == 5  # queued, running, two steps, finished


def test_the_bus_hands_events_to_subscribers_in_order():
    import asyncio

    async def scenario() -> list[int]:
        bus = EventBus(history=3)
        for number in range(5):
            bus.publish("progress", {"n": number})
        subscription, backlog = bus.subscribe(after=2)
        bus.publish("progress", {"n": 5})
        live = await subscription.get(timeout=5)
        bus.unsubscribe(subscription)
        assert bus.subscriber_count == 0
        assert json.loads(live.to_sse().split("data: ", 1)[1]) == {"n": 5}
        return [event.data["n"] for event in backlog] + [live.data["n"]]

    assert asyncio.run(scenario()) == [2, 3, 4, 5]


def test_a_slow_subscriber_loses_events_instead_of_memory():
    import asyncio

    async def scenario() -> tuple[int, int]:
        bus = EventBus(capacity=2)
        subscription, _ = bus.subscribe()
        for number in range(5):
            bus.publish("progress", {"n": number})
        await asyncio.sleep(0)  # let the loop deliver what the publishers scheduled
        return subscription.queue.qsize(), subscription.dropped

    assert asyncio.run(scenario()) == (2, 3)



def test_a_domain_error_is_answered_with_its_status_and_detail(settings):
    from server.errors import Conflict, DomainError, NotFound

    app = create_app(settings)

    def refused() -> None:
        raise Conflict("the run is busy")

    app.add_api_route("/api/refused", refused)
    app.router.routes.insert(0, app.router.routes.pop())  # ahead of the dashboard mounted at "/"
    with TestClient(app) as client:
        response = client.get("/api/refused")
    assert response.status_code == 409 and response.json() == {"detail": "the run is busy"}
    assert issubclass(NotFound, DomainError) and NotFound("no run").status == 404 and NotFound("no run").detail == "no run"


def test_services_speak_no_http():
    import ast

    services = Path(__file__).resolve().parents[2] / "server" / "services"
    for path in services.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                assert not name.startswith(("fastapi", "starlette", "server.api")), (path.name, name)


@pytest.mark.parametrize("telemetry", [False, True])
def test_fastapis_telemetry_hooks_run_per_request_only_when_alan_telemetry_asks(settings, monkeypatch, telemetry):
    """Off by default: FastAPI then looks up no OpenTelemetry provider per request (a cost under load for a lab
    that configures none); ``ALAN_TELEMETRY=1`` gives FastAPI's own behaviour back."""
    from opentelemetry import trace

    monkeypatch.setenv("ALAN_TELEMETRY", "1" if telemetry else "0")
    assert Settings.from_env().telemetry is telemetry
    lookups: list[object] = []
    original = trace.get_tracer_provider

    def counted():
        lookups.append(None)
        return original()

    monkeypatch.setattr(trace, "get_tracer_provider", counted)
    with TestClient(create_app(replace(settings, telemetry=telemetry))) as client:
        lookups.clear()
        for _ in range(3):
            assert client.get("/api/health").status_code == 200
    assert (len(lookups) >= 3) is telemetry, lookups
