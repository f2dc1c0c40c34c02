"""SQLite and PostgreSQL give the same answers through the API for the same data.

The same runs, trajectories, labels, goals, trials, checkpoints, metrics and jobs are written into a lab on
each backend through the lab's own services (the trajectory store, the label and goal routes, crud); then
every read route is asked the same questions on both, and the JSON answers (the bytes, for images) must be
equal. Timestamps differ between the two writes, so they are compared by form only: aware, in UTC.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import replace
from datetime import UTC, datetime
from typing import Any

import numpy as np
import pytest
from PIL import Image

from server.auth import add_operator
from storage import crud

from .conftest import lab_client, make_trajectory

pytestmark = pytest.mark.usefixtures("postgres_server")

TIMESTAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)$")
LABELLERS = ("operator", "Bob", "alice", "zoë")


def normalise(value: Any) -> Any:
    """``value`` with every timestamp replaced by "<utc>" once it is checked to be an aware UTC time."""
    if isinstance(value, dict):
        return {key: normalise(item) for key, item in value.items()}
    if isinstance(value, list):
        return [normalise(item) for item in value]
    if isinstance(value, str) and TIMESTAMP.match(value):
        moment = datetime.fromisoformat(value)
        assert moment.utcoffset() == UTC.utcoffset(None), f"a timestamp not in UTC: {value}"
        return "<utc>"
    return value


def png(seed: int) -> bytes:
    pixels = np.random.default_rng(seed).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def populate(client, lab) -> dict[str, Any]:
    """The same data, written the same way, whichever the backend; the ids the questions are about."""
    rng = np.random.default_rng(7)
    headers = {"operator": dict(client.headers)}
    with lab.sessions() as session:
        for name in LABELLERS[1:]:
            _, token = add_operator(session, name)
            headers[name] = {"Authorization": f"Bearer {token}"}
    runs, trajectories = [], []
    for number, (method, target, status) in enumerate(
        (("alan", "cabinet", "finished"), ("random", "cabinet", "running"), ("alan", "knife", "failed"))
    ):
        with lab.sessions() as session:
            run = crud.create_run(session, kitchen="kitchen1", target=target, method=method, preset="smoke",
                                  seed=number, name=f"run «{number}»",
                                  config={"schedule": {"random_trajectories": 1, "explore_trajectories": 3},
                                          "nested": {"b": [1, 2.5, None], "a": "é"}})
            crud.update_run(session, run.id, status=status, progress=0.25 * number)
            crud.add_checkpoint(session, run.id, 10 * (number + 1), f"runs/{run.id}/checkpoint.pt", {"loss": 0.5})
            crud.log_metrics(session, run.id, 1, {"loss/world_model": 2.0 - number, "explore/change_sum": 3.0})
            crud.log_metrics(session, run.id, 2, {"loss/world_model": 1.0 / 3, "loss/broken": math.inf})
        runs.append(run.id)
        for index in range(4):
            record = make_trajectory(rng, steps=3 + index, size=16, success=bool((index + number) % 3 == 0))
            if index == 2:  # two trajectories of a run with the same total change: the order's tie-break
                record = replace(record, change_sum=np.full_like(record.change_sum, 1.5))
            record = replace(record, phase="random" if index == 0 else "explore",
                             info={"interventions": index, "note": "ünïcode"})
            trajectories.append(lab.store.append(run.id, index, record))
    for number, trajectory_id in enumerate(trajectories[:9]):
        for labeller in LABELLERS[: 1 + number % len(LABELLERS)]:
            for round_ in range(1 + number % 2):  # some labels changed: their history has two revisions
                body = {"success": (number + round_ + len(labeller)) % 2 == 0, "note": f"{labeller} #{round_} ✓"}
                answer = client.put(f"/api/trajectories/{trajectory_id}/label", json=body, headers=headers[labeller])
                assert answer.status_code == 200, answer.text
    goals = []
    for number, target in enumerate(("cabinet", "knife", "cabinet")):
        form = {"kitchen": "kitchen1", "target": target, "name": f"goal {number}"}
        answer = client.post("/api/goals", files={"file": ("goal.png", png(number), "image/png")}, data=form)
        assert answer.status_code == 201, answer.text
        goals.append(answer.json()["id"])
    with lab.sessions() as session:
        trials = [
            crud.add_goal_trial(session, goal_id=goals[trial % 2], run_id=runs[trial % 3], trial=trial,
                                trajectory_id=trajectories[trial], distance=0.1 * trial,
                                oracle_success=None if trial == 3 else trial % 2 == 0).id
            for trial in range(5)
        ]
        job = crud.create_job(session, "segmenter", params={"epochs": 3})
        crud.update_job(session, job.id, status="finished", progress=1.0, message="done", result={"iou": 0.75})
        crud.create_job(session, "explore", run_id=runs[1], params={"preset": "smoke"})
    for trial_id, verdict in zip(trials[:3], (True, False, True), strict=True):
        answer = client.put(f"/api/reach/trials/{trial_id}/label", json={"success": verdict})
        assert answer.status_code == 200, answer.text
    return {"runs": runs, "trajectories": trajectories, "goals": goals, "headers": headers}


def questions(data: dict[str, Any]) -> list[tuple[str, dict[str, Any], str]]:
    """(path, query, who asks) of every read route, over what ``populate`` wrote."""
    runs, trajectories, goals = data["runs"], data["trajectories"], data["goals"]
    asked: list[tuple[str, dict[str, Any], str]] = [
        ("/api/runs", {}, "operator"),
        ("/api/runs", {"method": "alan"}, "operator"),
        ("/api/runs", {"limit": 2, "offset": 1}, "operator"),
        ("/api/labels/agreement", {}, "operator"),
        ("/api/labels/agreement", {"run_id": runs[0]}, "operator"),
        ("/api/metrics/successes", {}, "operator"),
        ("/api/metrics/successes", {"source": "human"}, "operator"),
        ("/api/metrics/successes", {"run_id": runs[:2]}, "operator"),
        ("/api/metrics/reach", {}, "operator"),
        ("/api/metrics/reach", {"source": "human"}, "operator"),
        ("/api/goals", {}, "operator"),
        ("/api/goals", {"target": "cabinet"}, "operator"),
        ("/api/reach", {}, "operator"),
        ("/api/reach", {"goal_id": goals[0]}, "operator"),
        ("/api/reach", {"run_id": runs[1]}, "operator"),
        ("/api/jobs", {}, "operator"),
        ("/api/operators/me", {}, "Bob"),
        ("/api/runs/999", {}, "operator"),
        ("/api/trajectories/99999", {}, "operator"),
    ]
    for order in ("index", "change", "newest"):
        for who in ("operator", "zoë"):
            asked.append(("/api/trajectories", {"order": order}, who))
    for query in ({"run_id": runs[0]}, {"method": "alan", "success": True}, {"phase": "random"},
                  {"labelled": True}, {"labelled": False}, {"limit": 3, "offset": 4, "order": "change"}):
        asked.append(("/api/trajectories", query, "alice"))
    for run_id in runs:
        asked += [(f"/api/runs/{run_id}", {}, "operator"), (f"/api/runs/{run_id}/checkpoints", {}, "operator"),
                  (f"/api/metrics/runs/{run_id}", {}, "operator"),
                  (f"/api/metrics/runs/{run_id}", {"prefix": "loss/"}, "operator")]
    for trajectory_id in trajectories:
        asked += [(f"/api/trajectories/{trajectory_id}", {}, who) for who in ("operator", "Bob")]
        asked += [(f"/api/trajectories/{trajectory_id}/labels", {}, "operator"),
                  (f"/api/trajectories/{trajectory_id}/labels/history", {}, "operator")]
    for goal_id in goals:
        asked.append((f"/api/goals/{goal_id}", {}, "operator"))
    for job in (1, 2):
        asked.append((f"/api/jobs/{job}", {}, "operator"))
    return asked


IMAGES = ("frames/0.png", "frames/3.png", "change/2.png")


def answers(client, data: dict[str, Any]) -> dict[str, Any]:
    """Every question's status and normalised JSON answer, and the bytes of stored images."""
    found: dict[str, Any] = {}
    for path, query, who in questions(data):
        response = client.get(path, params=query, headers=data["headers"][who])
        key = f"{who} GET {path} {sorted(query.items())}"
        found[key] = (response.status_code, normalise(response.json()))
        assert response.status_code in (200, 404), (key, response.text)
    for trajectory_id in data["trajectories"]:
        for image in IMAGES:
            response = client.get(f"/api/trajectories/{trajectory_id}/{image}")
            found[f"GET {trajectory_id}/{image}"] = (response.status_code, response.content)
    for goal_id in data["goals"]:
        response = client.get(f"/api/goals/{goal_id}/image.png")
        found[f"GET goal {goal_id}"] = (response.status_code, response.content)
    return found


def test_sqlite_and_postgresql_answer_alike(settings, tmp_path, postgres_server):
    from benchmarks.postgres import scratch_database

    results = {}
    with scratch_database(postgres_server.url, "test_parity") as postgres_url:
        for backend, url in (("sqlite", f"sqlite:///{tmp_path / 'parity.db'}"), ("postgresql", postgres_url)):
            data_dir = tmp_path / backend
            with lab_client(replace(settings, data_dir=data_dir, db_url=url)) as client:
                assert client.get("/api/health").json()["database"] == backend
                data = populate(client, client.app.state.lab)
                results[backend] = (data["runs"], data["trajectories"], data["goals"], answers(client, data))
    sqlite, postgresql = results["sqlite"], results["postgresql"]
    assert sqlite[:3] == postgresql[:3], "the same writes gave different ids"
    differ = [key for key in sqlite[3] if sqlite[3][key] != postgresql[3].get(key)]
    assert set(sqlite[3]) == set(postgresql[3])
    assert not differ, "\n".join(f"{key}:\n  sqlite     {sqlite[3][key]}\n  postgresql {postgresql[3][key]}"
                                 for key in differ[:5])
    # The questions were about something: most of them found it.
    assert sum(status == 200 for status, _ in sqlite[3].values()) > 0.9 * len(sqlite[3])
    trajectories = sqlite[3]["operator GET /api/trajectories [('order', 'index')]"][1]
    assert trajectories["total"] == 12 and any(item["my_label"] for item in trajectories["items"])
