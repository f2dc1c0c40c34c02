"""``/api/runs``: creation (methods x seeds), validation, listing, details and the state rules of start/stop/resume."""

from __future__ import annotations

import pytest

from storage import crud

from ..conftest import add_run

BODY = {"kitchen": "kitchen1", "target": "cabinet", "preset": "smoke", "start": False}


def test_create_needs_an_operator(client, anonymous):
    assert anonymous.post("/api/runs", json={**BODY, "method": "alan"}).status_code == 401
    wrong = client.post("/api/runs", json={**BODY, "method": "alan"}, headers={"Authorization": "Bearer nope"})
    assert wrong.status_code == 403
    assert client.get("/api/runs").json() == []


def test_create_several_methods_and_seeds_side_by_side(client, auth):
    response = client.post("/api/runs", json={**BODY, "methods": ["alan", "ec"], "seeds": [0, 1]}, headers=auth)
    assert response.status_code == 201
    runs = response.json()
    assert [(run["method"], run["seed"]) for run in runs] == [("alan", 0), ("alan", 1), ("ec", 0), ("ec", 1)]
    assert {run["status"] for run in runs} == {"queued"}
    assert {run["job_id"] for run in runs} == {None}
    assert {run["total_trajectories"] for run in runs} == {4}
    detail = client.get(f"/api/runs/{runs[3]['id']}").json()
    assert detail["config"]["method"] == "ec" and detail["config"]["seed"] == 1
    assert detail["config"]["preset"] == "smoke" and detail["checkpoints"] == 0


def test_create_with_a_trajectory_budget(client, auth):
    (run,) = client.post("/api/runs", json={**BODY, "method": "random", "trajectories": 7}, headers=auth).json()
    assert run["total_trajectories"] == 7 and run["trajectory_count"] == 0


@pytest.mark.parametrize(
    "change",
    [
        {"kitchen": "kitchen3"},
        {"target": "knife", "kitchen": "kitchen2"},
        {"method": None},
        {"method": "dreamer"},
        {"preset": "huge"},
        {"seeds": [-1]},
        {"trajectories": 0},
        {"colour": "red"},
    ],
)
def test_create_rejects_bad_requests(client, auth, change):
    body = {**BODY, "method": "alan", **change}
    if body["method"] is None:
        del body["method"]
    response = client.post("/api/runs", json=body, headers=auth)
    assert response.status_code == 422, response.text
    assert response.json()["detail"]
    assert client.get("/api/runs").json() == []


def test_list_filters_and_newest_first(client, lab):
    first, _ = add_run(lab, method="alan", successes=(True, False))
    second, _ = add_run(lab, method="ec", successes=(False,))
    runs = client.get("/api/runs").json()
    assert [run["id"] for run in runs] == [second.id, first.id]
    assert runs[1]["trajectory_count"] == 2 and runs[1]["success_count"] == 1
    assert [run["id"] for run in client.get("/api/runs", params={"method": "ec"}).json()] == [second.id]
    assert client.get("/api/runs", params={"status": "running"}).json() == []
    assert client.get("/api/runs", params={"method": "nope"}).status_code == 422


def test_unknown_runs_are_404(client, auth):
    assert client.get("/api/runs/404").status_code == 404
    for action in ("start", "stop", "resume"):
        response = client.post(f"/api/runs/404/{action}", headers=auth)
        assert response.status_code == 404 and "no run" in response.json()["detail"]
    assert client.get("/api/runs/not-a-number").status_code == 422


def test_wrong_states_are_409(client, lab, auth):
    finished, _ = add_run(lab, status="finished")
    for action in ("start", "stop", "resume"):
        response = client.post(f"/api/runs/{finished.id}/{action}", headers=auth)
        assert response.status_code == 409, action
        assert "finished" in response.json()["detail"]
    (queued,) = client.post("/api/runs", json={**BODY, "method": "alan"}, headers=auth).json()
    assert client.post(f"/api/runs/{queued['id']}/resume", headers=auth).status_code == 409


def test_actions_need_an_operator(client, lab, anonymous):
    run, _ = add_run(lab, status="stopped")
    for action in ("start", "stop", "resume"):
        assert anonymous.post(f"/api/runs/{run.id}/{action}").status_code == 401


def test_stopping_a_run_that_was_never_started(client, auth):
    (run,) = client.post("/api/runs", json={**BODY, "method": "alan"}, headers=auth).json()
    stopped = client.post(f"/api/runs/{run['id']}/stop", headers=auth)
    assert stopped.status_code == 202 and stopped.json()["status"] == "stopped"
    assert client.get(f"/api/runs/{run['id']}").json()["status"] == "stopped"
    assert client.post(f"/api/runs/{run['id']}/start", headers=auth).status_code == 409


def test_goal_reaching_companion_runs_are_listed_only_when_asked(client, lab):
    exploration, _ = add_run(lab, successes=(True,))
    from storage import crud

    with lab.sessions() as session:
        companion = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke",
                                    config={"reach": {"source_run": exploration.id, "goal_id": 1}})
    assert [run["id"] for run in client.get("/api/runs").json()] == [exploration.id]
    listed = client.get("/api/runs", params={"include_reach": True}).json()
    assert [run["id"] for run in listed] == [companion.id, exploration.id]
    curves = client.get("/api/metrics/successes").json()["runs"]
    assert [curve["run_id"] for curve in curves] == [exploration.id]


def test_runs_count_oracle_and_human_successes_apart(client, lab, auth):
    run, ids = add_run(lab, successes=(True, False, False))
    assert client.put(f"/api/trajectories/{ids[1]}/label", json={"success": True}, headers=auth).status_code == 200
    assert client.put(f"/api/trajectories/{ids[2]}/label", json={"success": False}, headers=auth).status_code == 200
    listed = client.get("/api/runs").json()
    assert [(r["id"], r["success_count"], r["labelled_count"], r["human_success_count"]) for r in listed] == [(run.id, 1, 2, 1)]
    detail = client.get(f"/api/runs/{run.id}").json()
    assert (detail["success_count"], detail["labelled_count"], detail["human_success_count"]) == (1, 2, 1)


def test_a_runs_checkpoints_by_step(client, lab):
    run, _ = add_run(lab, successes=(False,))
    with lab.sessions() as session:
        for step in (8, 3):
            crud.add_checkpoint(session, run.id, step=step, path=f"runs/{run.id}/checkpoint-{step}.pt")
    listed = client.get(f"/api/runs/{run.id}/checkpoints").json()
    assert [(c["step"], c["path"]) for c in listed] == [(3, f"runs/{run.id}/checkpoint-3.pt"), (8, f"runs/{run.id}/checkpoint-8.pt")]
    assert client.get("/api/runs/999/checkpoints").status_code == 404


def test_a_fleet_runs_robots_with_their_trajectories_and_newest_weights(client, lab):
    import numpy as np

    from ..conftest import make_trajectory

    fleet, _ = add_run(lab)
    plain, _ = add_run(lab, successes=(False,))
    rng = np.random.default_rng(0)
    for index, (robot, version) in enumerate([(0, 0), (1, 0), (1, 2), (0, 3), (1, 3)]):
        trajectory = make_trajectory(rng)
        trajectory.info.update(robot=robot, weights_version=version)
        lab.store.append(fleet.id, index, trajectory)
    listed = {run["id"]: run["robots"] for run in client.get("/api/runs").json()}
    assert listed == {fleet.id: 2, plain.id: 0}
    detail = client.get(f"/api/runs/{fleet.id}").json()
    assert detail["robot_counts"] == [{"robot": 0, "trajectories": 2, "weights_version": 3},
                                      {"robot": 1, "trajectories": 3, "weights_version": 3}]
    assert client.get(f"/api/runs/{plain.id}").json()["robot_counts"] == []


def test_a_fleet_needs_the_labs_ray_cluster_and_a_run_started_at_once(client, auth):
    fleet = {**BODY, "method": "random", "start": True, "robots": 2}
    refused = client.post("/api/runs", json=fleet, headers=auth)
    assert refused.status_code == 422 and "ALAN_RAY_ADDRESS" in refused.json()["detail"]
    assert client.post("/api/runs", json={**fleet, "start": False}, headers=auth).status_code == 422
    assert client.post("/api/runs", json={**fleet, "robots": 0}, headers=auth).status_code == 422
    assert client.get("/api/runs").json() == []
