"""``/api/metrics``: cumulative coincidental successes per run and per method, run curves, the reach table."""

from __future__ import annotations

import math

from storage import crud

from ..conftest import add_run
from .test_reach import goal


def test_success_curves_by_oracle_and_by_label(client, lab, auth):
    first, ids = add_run(lab, method="alan", successes=(False, True, True))
    second, _ = add_run(lab, method="alan", successes=(True, False))
    other, _ = add_run(lab, method="ec", successes=(False,))
    oracle = client.get("/api/metrics/successes", params={"run_id": [first.id, second.id, other.id]}).json()
    curves = {curve["run_id"]: curve["cumulative"] for curve in oracle["runs"]}
    assert curves == {first.id: [0, 1, 2], second.id: [1, 1], other.id: [0]}
    by_method = {(m["method"], m["target"]): (m["runs"], m["mean"]) for m in oracle["methods"]}
    assert by_method == {("alan", "cabinet"): (2, [0.5, 1.0]), ("ec", "cabinet"): (1, [0.0])}

    client.put(f"/api/trajectories/{ids[0]}/label", json={"success": True}, headers=auth)
    human = client.get("/api/metrics/successes", params={"run_id": first.id, "source": "human"}).json()
    assert human["source"] == "human" and human["runs"][0]["cumulative"] == [1, 1, 1]
    assert len(client.get("/api/metrics/successes").json()["runs"]) == 3
    assert client.get("/api/metrics/successes", params={"source": "crowd"}).status_code == 422


def test_run_curves(client, lab):
    run, _ = add_run(lab)
    with lab.sessions() as session:
        crud.log_metrics(session, run.id, 1, {"loss/world_model": 2.0, "explore/change_sum": 5.0})
        crud.log_metrics(session, run.id, 2, {"loss/world_model": 1.5, "loss/broken": math.inf})
    points = client.get(f"/api/metrics/runs/{run.id}").json()
    assert [(p["name"], p["step"], p["value"]) for p in points] == [
        ("explore/change_sum", 1, 5.0), ("loss/broken", 2, None), ("loss/world_model", 1, 2.0), ("loss/world_model", 2, 1.5),
    ]
    losses = client.get(f"/api/metrics/runs/{run.id}", params={"prefix": "loss/w"}).json()
    assert [p["value"] for p in losses] == [2.0, 1.5]
    assert client.get("/api/metrics/runs/999").status_code == 404


def test_reach_table_by_method_and_object(client, lab, auth):
    cabinet = goal(client, auth)
    alan, ids = add_run(lab, method="alan", successes=(False,))
    ec, _ = add_run(lab, method="ec", successes=(False,))
    with lab.sessions() as session:
        for trial, success in enumerate((True, False, True, None)):
            crud.add_goal_trial(session, goal_id=cabinet, run_id=alan.id, trial=trial, oracle_success=success)
        crud.add_goal_trial(session, goal_id=cabinet, run_id=ec.id, trial=0, oracle_success=False)
    table = client.get("/api/metrics/reach").json()
    assert table["source"] == "oracle"
    assert [(c["method"], c["target"], c["trials"], c["successes"]) for c in table["cells"]] == [
        ("alan", "cabinet", 3, 2), ("ec", "cabinet", 1, 0),
    ]
    assert table["cells"][0]["success_rate"] == 2 / 3
    assert client.get("/api/metrics/reach", params={"source": "human"}).json()["cells"] == []
