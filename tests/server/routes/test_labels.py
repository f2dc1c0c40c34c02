"""Labels: set and change as the calling operator, history, agreement with the oracle and between labellers."""

from __future__ import annotations

from dataclasses import replace

import pytest

from server.auth import add_operator

from ..conftest import add_run


@pytest.fixture
def settings(settings, db_url):
    """This module's labs run on SQLite and on PostgreSQL (``db_url``)."""
    return replace(settings, db_url=db_url)


@pytest.fixture
def second(lab) -> dict[str, str]:
    with lab.sessions() as session:
        _, token = add_operator(session, "bob")
    return {"Authorization": f"Bearer {token}"}


def test_set_and_change_a_label(client, lab, auth):
    _, ids = add_run(lab, successes=(True,))
    first = client.put(f"/api/trajectories/{ids[0]}/label", json={"success": False, "note": "door ajar"}, headers=auth)
    assert first.status_code == 200
    assert first.json() | {"created_at": None} == {
        "trajectory_id": ids[0], "labeller": "operator", "success": False, "note": "door ajar", "created_at": None,
    }
    changed = client.put(f"/api/trajectories/{ids[0]}/label", json={"success": True}, headers=auth)
    assert changed.json()["success"] is True and changed.json()["note"] == ""
    current = client.get(f"/api/trajectories/{ids[0]}/labels").json()
    assert [(label["labeller"], label["success"]) for label in current] == [("operator", True)]
    history = client.get(f"/api/trajectories/{ids[0]}/labels/history").json()
    assert [(label["success"], label["note"]) for label in history] == [(False, "door ajar"), (True, "")]


def test_label_errors(client, lab, auth, anonymous):
    _, ids = add_run(lab, successes=(True,))
    assert anonymous.put(f"/api/trajectories/{ids[0]}/label", json={"success": True}).status_code == 401
    assert client.put("/api/trajectories/999/label", json={"success": True}, headers=auth).status_code == 404
    for body in ({}, {"success": "perhaps"}, {"success": True, "note": "x" * 3000}, {"success": True, "who": "me"}):
        response = client.put(f"/api/trajectories/{ids[0]}/label", json=body, headers=auth)
        assert response.status_code == 422, body
    assert client.get("/api/trajectories/999/labels").status_code == 404
    assert client.get("/api/trajectories/999/labels/history").status_code == 404
    assert client.get(f"/api/trajectories/{ids[0]}/labels").json() == []


def test_agreement_with_the_oracle_and_between_labellers(client, lab, auth, second):
    _, ids = add_run(lab, successes=(True, True, False, False))
    for trajectory_id, verdict in zip(ids, (True, False, False, False), strict=True):
        client.put(f"/api/trajectories/{trajectory_id}/label", json={"success": verdict}, headers=auth)
    for trajectory_id, verdict in zip(ids[:2], (True, True), strict=True):
        client.put(f"/api/trajectories/{trajectory_id}/label", json={"success": verdict}, headers=second)
    stats = client.get("/api/labels/agreement").json()
    by_name = {entry["labeller"]: entry for entry in stats["labellers"]}
    assert by_name["operator"]["labels"] == 4 and by_name["operator"]["successes"] == 1
    assert by_name["operator"]["oracle_agreement"] == 0.75
    # Observed 0.75; both raters' rates give chance agreement 0.5, so kappa = (0.75 - 0.5) / 0.5.
    assert by_name["operator"]["oracle_kappa"] == pytest.approx(0.5)
    assert by_name["bob"]["oracle_agreement"] == 1.0 and by_name["bob"]["oracle_kappa"] is None
    (pair,) = stats["pairs"]
    assert (pair["first"], pair["second"], pair["common"], pair["agreement"]) == ("bob", "operator", 2, 0.5)
    empty = client.get("/api/labels/agreement", params={"run_id": 999}).json()
    assert empty == {"labellers": [], "pairs": []}


def test_concurrent_labelling_loses_nothing(client, lab, auth, second):
    from concurrent.futures import ThreadPoolExecutor

    _, ids = add_run(lab, successes=(False,) * 10)
    requests = [(trajectory_id, headers, round_) for trajectory_id in ids for headers in (auth, second)
                for round_ in range(3)]

    def put(request) -> int:
        trajectory_id, headers, round_ = request
        body = {"success": round_ % 2 == 0, "note": f"round {round_}"}
        return client.put(f"/api/trajectories/{trajectory_id}/label", json=body, headers=headers).status_code

    with ThreadPoolExecutor(max_workers=8) as pool:
        statuses = list(pool.map(put, requests))
    assert statuses == [200] * len(requests)
    for trajectory_id in ids:
        assert len(client.get(f"/api/trajectories/{trajectory_id}/labels/history").json()) == 6
        assert len(client.get(f"/api/trajectories/{trajectory_id}/labels").json()) == 2
