"""``/api/metrics``: cumulative coincidental successes per run and per method, the runs paired by seed, run curves,
the reach table."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from storage import crud

from ..conftest import add_run, make_trajectory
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


def _seeded_run(lab, method, seed, explored, target="cabinet", random=(False,), preset="smoke"):
    """A finished run of ``seed`` whose random phase has the verdicts ``random`` and its explored ones ``explored``."""
    rng = np.random.default_rng(seed)
    with lab.sessions() as session:
        run = crud.create_run(session, kitchen="kitchen1", target=target, method=method, preset=preset, seed=seed,
                              config={})
        run = crud.update_run(session, run.id, status="finished")
    phases = [("random", success) for success in random] + [("explore", success) for success in explored]
    ids = [lab.store.append(run.id, index, dataclasses.replace(make_trajectory(rng, success=success), phase=phase))
           for index, (phase, success) in enumerate(phases)]
    return run, ids


def test_runs_pair_by_seed_over_the_explored_trajectories_both_reached(client, lab, auth):
    # Seeds 0-2 of alan and lexa on the cabinet; random's seed 0 only; a second, later alan seed-2 run replaces the
    # first; lexa's seed 1 still going (2 explored), so seed 1 compares the first 2. Random phases full of successes
    # count for neither.
    F, T = False, True
    _seeded_run(lab, "alan", 0, (T, T, F, T), random=(T, T))
    _seeded_run(lab, "alan", 1, (F, T, T, F))
    _seeded_run(lab, "alan", 2, (F, F, F, F))
    later, _ = _seeded_run(lab, "alan", 2, (T, F, T, T))
    _seeded_run(lab, "lexa", 0, (F, F, T, F))
    lexa1, lexa1_ids = _seeded_run(lab, "lexa", 1, (F, F))
    _seeded_run(lab, "lexa", 2, (F, T, F, F))
    _seeded_run(lab, "random", 0, (F, F, F, F))
    _seeded_run(lab, "lexa", 0, (T, T, T, T), target="knife")  # another object, no alan run: no pair
    _seeded_run(lab, "ec", 0, (T, T, T, T), preset="small")  # another preset: pairs with no smoke run
    paired = client.get("/api/metrics/paired").json()
    assert paired["source"] == "oracle"
    pairs = {(c["target"], c["method"], c["against"]): c for c in paired["comparisons"]}
    assert set(pairs) == {("cabinet", "alan", "lexa"), ("cabinet", "alan", "random"), ("cabinet", "lexa", "random")}
    lexa = pairs[("cabinet", "alan", "lexa")]
    assert [(s["seed"], s["explored"], s["successes"], s["against_successes"]) for s in lexa["seeds"]] == [
        (0, 4, 3, 1), (1, 2, 1, 0), (2, 4, 3, 1)]
    assert lexa["seeds"][2]["run_id"] == later.id and lexa["seeds"][1]["against_run_id"] == lexa1.id
    assert lexa["preset"] == "smoke"
    # Differences +2, +1, +2: only the observed signs reach the mean, 1 of 8; the other way every assignment does.
    assert lexa["mean_difference"] == pytest.approx(5 / 3)
    assert lexa["p_method_above"] == pytest.approx(1 / 8) and lexa["p_against_above"] == 1.0
    assert [s["seed"] for s in pairs[("cabinet", "alan", "random")]["seeds"]] == [0]

    # By the labels: an unlabelled trajectory is no success, so labelling lexa seed 1's two explored ones a success
    # turns seed 1's difference to 0 - 2.
    for trajectory_id in lexa1_ids[1:]:
        client.put(f"/api/trajectories/{trajectory_id}/label", json={"success": True}, headers=auth)
    human = client.get("/api/metrics/paired", params={"source": "human"}).json()
    seeds = next(c for c in human["comparisons"] if c["against"] == "lexa" and c["method"] == "alan")["seeds"]
    assert [(s["seed"], s["successes"], s["against_successes"]) for s in seeds] == [(0, 0, 0), (1, 0, 2), (2, 0, 0)]
    assert client.get("/api/metrics/paired", params={"run_id": [later.id]}).json()["comparisons"] == []
    assert client.get("/api/metrics/paired", params={"source": "crowd"}).status_code == 422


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
