"""Reads need an operator; ``/api/session``'s cookie carries it for GET and HEAD only; revocation; failed attempts."""

from __future__ import annotations

from dataclasses import replace
from datetime import UTC, datetime

import pytest
from fastapi.testclient import TestClient

from server.auth import AuthenticatedOperator, FailureLimit, OperatorCache, SessionCookies
from storage import crud

from ..conftest import WAIT, add_run, lab_client, read_events


def sign_in(client: TestClient, token: str) -> TestClient:
    """A client of the same app with no Authorization header, holding the session cookie ``token`` opened."""
    browser = TestClient(client.app)
    response = browser.post("/api/session", headers={"Authorization": f"Bearer {token}"})
    assert response.status_code == 200, response.text
    return browser


def test_reads_need_an_operator_except_health_catalog_dashboard_and_openapi(client, lab, anonymous):
    _, ids = add_run(lab, successes=(True,))
    for path in ("/api/runs", f"/api/trajectories/{ids[0]}", f"/api/trajectories/{ids[0]}/frames/0.png",
                 "/api/trajectories", f"/api/trajectories/{ids[0]}/labels", "/api/labels/agreement", "/api/goals",
                 "/api/metrics/successes", "/api/jobs", "/api/operators/me"):
        refused = anonymous.get(path)
        assert refused.status_code == 401, path
        assert refused.headers["www-authenticate"] == "Bearer" and "token" in refused.json()["detail"]
        assert client.get(path).status_code == 200, path
    for path in ("/api/health", "/api/catalog", "/", "/js/api.js", "/openapi.json", "/docs"):
        assert anonymous.get(path).status_code == 200, path


def test_the_session_cookie_is_signed_expiring_and_not_the_token(client, token, lab):
    response = client.post("/api/session")
    assert response.status_code == 200
    assert response.json()["name"] == "operator" and set(response.json()) == {"id", "name", "created_at"}
    header = response.headers["set-cookie"]
    attributes = {part.strip().split("=")[0].lower(): part.strip() for part in header.split(";")}
    value = header.split(";")[0].split("=", 1)[1]
    assert header.startswith("alan_session=") and token not in header
    assert lab.cookies.claimed_id(value) == response.json()["id"]
    assert "httponly" in attributes and attributes["path"] == "Path=/api"
    assert attributes["samesite"] == "SameSite=Strict"
    assert 0 < int(attributes["max-age"].split("=")[1]) <= 12 * 3600


def test_the_cookie_authenticates_reads_images_and_the_event_stream_but_not_changes(client, lab, token, gate):
    _, ids = add_run(lab, successes=(True,))
    browser = sign_in(client, token)
    assert browser.get("/api/operators/me").json()["name"] == "operator"
    frame = browser.get(f"/api/trajectories/{ids[0]}/frames/0.png")
    assert frame.status_code == 200 and frame.headers["content-type"] == "image/png"
    job_id = lab.jobs.submit(gate.name, {})
    gate.release.set()
    lab.jobs.wait(job_id, timeout=WAIT)
    assert read_events(browser, {}, job_id)[-1][1]["status"] == "finished"
    # Changes need the header (a cross-site page can make the browser send the cookie, never the header).
    for method, path, body in (("PUT", f"/api/trajectories/{ids[0]}/label", {"success": True}),
                               ("POST", "/api/runs", {"kitchen": "kitchen1", "target": "cabinet", "method": "alan"}),
                               ("POST", "/api/session", None)):
        refused = browser.request(method, path, json=body)
        assert refused.status_code == 401 and "reads only" in refused.json()["detail"], (method, path)
    with lab.read_sessions() as session:
        assert crud.current_labels(session, ids[0]) == []


def test_signing_out_clears_the_cookie(client, token):
    browser = sign_in(client, token)
    response = browser.delete("/api/session")
    assert response.status_code == 204
    assert "alan_session=" in response.headers["set-cookie"] and "Max-Age=0" in response.headers["set-cookie"]
    assert browser.get("/api/runs").status_code == 401


def test_a_tampered_or_expired_cookie_is_refused(client, lab, token):
    browser = sign_in(client, token)
    value = browser.cookies["alan_session"]
    operator_id, expires, signature = value.split(".")
    for forged in (f"{operator_id}.{int(expires) + 3600}.{signature}", f"{operator_id}.{expires}.{signature[::-1]}",
                   "1.2.3", "garbage"):
        browser.cookies.clear()
        browser.cookies.set("alan_session", forged, path="/api")
        refused = browser.get("/api/runs")
        assert refused.status_code == 401 and "sign in again" in refused.json()["detail"]
    me = AuthenticatedOperator(id=1, name="operator", created_at=datetime.now(UTC), token_hash="ab" * 32)
    later = [1000.0]
    cookies = SessionCookies(b"key", lifetime_s=60, clock=lambda: later[0])
    issued = cookies.issue(me)
    assert cookies.verify(issued, me)
    later[0] += 61
    assert not cookies.verify(issued, me)
    assert not SessionCookies(b"another key", 60, clock=lambda: 1000.0).verify(issued, me)


def test_rotating_a_token_ends_its_cookie_and_the_token_within_the_cache_lifetime(settings):
    with lab_client(replace(settings, auth_cache_seconds=0.0)) as client:
        token = client.headers["Authorization"].split()[1]
        browser = sign_in(client, token)
        assert browser.get("/api/runs").status_code == 200
        with client.app.state.lab.sessions() as session:
            fresh = crud.rotate_token(session, "operator")
        assert browser.get("/api/runs").status_code == 401
        assert client.get("/api/runs").status_code == 403
        assert client.get("/api/runs", headers={"Authorization": f"Bearer {fresh}"}).status_code == 200


def test_the_operator_cache_trusts_a_token_for_its_lifetime_only(lab):
    now = [0.0]
    cache = OperatorCache(lab.read_sessions, ttl_s=5.0, clock=lambda: now[0])
    with lab.sessions() as session:
        operator, token = crud.create_operator(session, "ada")
    assert cache.by_token(token).name == "ada" and cache.by_id(operator.id).name == "ada"
    with lab.sessions() as session:
        crud.delete_operator(session, "ada")
    now[0] = 4.9  # removed, but still trusted from the cache
    assert cache.by_token(token).name == "ada" and cache.by_id(operator.id).name == "ada"
    now[0] = 5.1
    assert cache.by_token(token) is None and cache.by_id(operator.id) is None
    assert cache.by_token("never issued") is None


def test_repeated_failed_authentication_is_429_with_retry_after(settings):
    with lab_client(replace(settings, auth_failure_limit=3)) as client:
        for _ in range(3):
            assert client.get("/api/runs", headers={"Authorization": "Bearer wrong"}).status_code == 403
        for headers in ({"Authorization": "Bearer wrong"}, {}):  # the right token too, from this address
            limited = client.get("/api/runs", headers=headers)
            assert limited.status_code == 429
            assert "too many failed authentications" in limited.json()["detail"]
            assert 0 < int(limited.headers["retry-after"]) <= 60
        assert client.get("/api/health").status_code == 200


@pytest.mark.parametrize("failures", [9, 10])
def test_the_failure_limit_counts_per_address_within_its_window(failures):
    now = [0.0]
    limit = FailureLimit(limit=10, window_s=60.0, clock=lambda: now[0])
    for _ in range(failures):
        limit.failed("10.0.0.1")
        now[0] += 1.0
    assert limit.retry_after("10.0.0.2") == 0.0
    if failures < 10:
        assert limit.retry_after("10.0.0.1") == 0.0
    else:
        assert limit.retry_after("10.0.0.1") == pytest.approx(50.0)
        now[0] = 60.5  # the first failure has aged out
        assert limit.retry_after("10.0.0.1") == 0.0
