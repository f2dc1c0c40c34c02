"""``/api/reach``: the checks before goal reaching starts, the trials, and an operator's verdict on one."""

from __future__ import annotations

import numpy as np

from storage import crud
from storage.models import Goal

from ..conftest import add_run
from .test_goals import encoded, upload


def goal(client, auth, kitchen: str = "kitchen1", target: str = "cabinet") -> int:
    response = upload(client, auth, encoded(np.zeros((32, 32, 3), dtype=np.uint8)), kitchen=kitchen, target=target)
    assert response.status_code == 201
    return response.json()["id"]


def test_reach_refuses_what_it_cannot_do(client, lab, auth, anonymous):
    goal_id = goal(client, auth)
    other_kitchen = goal(client, auth, kitchen="kitchen2", target="shelf")
    finished, _ = add_run(lab, successes=(False,))
    running, _ = add_run(lab, successes=(False,), status="running")
    empty, _ = add_run(lab, successes=())
    body = {"goal_id": goal_id, "run_ids": [finished.id]}
    assert anonymous.post("/api/reach", json=body).status_code == 401
    assert client.post("/api/reach", json={**body, "goal_id": 999}, headers=auth).status_code == 404
    assert client.post("/api/reach", json={**body, "run_ids": [999]}, headers=auth).status_code == 404
    mismatch = client.post("/api/reach", json={**body, "goal_id": other_kitchen}, headers=auth)
    assert mismatch.status_code == 422 and "kitchen2" in mismatch.json()["detail"]
    busy = client.post("/api/reach", json={**body, "run_ids": [finished.id, running.id]}, headers=auth)
    assert busy.status_code == 409 and "running" in busy.json()["detail"]
    nothing = client.post("/api/reach", json={**body, "run_ids": [empty.id]}, headers=auth)
    assert nothing.status_code == 409 and "no trajectories" in nothing.json()["detail"]
    for bad in ({**body, "run_ids": []}, {**body, "executions": 0}, {**body, "trials": 3}):
        assert client.post("/api/reach", json=bad, headers=auth).status_code == 422, bad
    assert client.get("/api/jobs").json() == [], "no job starts when any check fails"


def test_trials_list_and_operator_verdicts(client, lab, auth, anonymous):
    goal_id = goal(client, auth)
    run, ids = add_run(lab, successes=(False, True))
    with lab.sessions() as session:
        for trial, trajectory_id in enumerate(ids):
            crud.add_goal_trial(session, goal_id=goal_id, run_id=run.id, trial=trial, trajectory_id=trajectory_id,
                                distance=0.5 + trial)
    trials = client.get("/api/reach", params={"goal_id": goal_id}).json()
    assert [(t["trial"], t["trajectory_id"], t["human_success"]) for t in trials] == [(0, ids[0], None), (1, ids[1], None)]
    assert client.get("/api/reach", params={"run_id": 999}).json() == []
    judged = client.put(f"/api/reach/trials/{trials[1]['id']}/label", json={"success": True}, headers=auth)
    assert judged.status_code == 200 and judged.json()["human_success"] is True
    assert anonymous.put(f"/api/reach/trials/{trials[1]['id']}/label", json={"success": True}).status_code == 401
    assert client.put("/api/reach/trials/999/label", json={"success": True}, headers=auth).status_code == 404
    with lab.read_sessions() as session:
        assert session.get(Goal, goal_id).trials[1].human_success is True
