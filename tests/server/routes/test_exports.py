"""``/api/exports``: an export job with progress events, its archive behind the token, and clear refusals."""

from __future__ import annotations

import io
import json
import tarfile

import numpy as np

from storage import crud
from tests.export.validator import validate, write_expected
from tests.server.conftest import WAIT, read_events
from tests.storage.factories import make_trajectory


def _run_with_trajectories(lab, count: int = 3):
    rng = np.random.default_rng(9)
    with lab.sessions() as session:
        run = crud.create_run(session, kitchen="kitchen1", target="pan", method="alan", preset="smoke", seed=1)
    records, ids = [], []
    for index in range(count):
        record = make_trajectory(rng, steps=4, success=index == 2)
        record.proprio = rng.normal(size=(5, 15)).astype(np.float32)
        ids.append(lab.store.append(run.id, index, record))
        records.append(record)
    return run, records, ids


def test_an_export_job_reports_progress_and_serves_a_tar_that_lerobot_reads(client, auth, lab, tmp_path, anonymous):
    run, records, ids = _run_with_trajectories(lab)
    with lab.sessions() as session:
        _, second = crud.create_operator(session, "ben")
    ben = {"Authorization": f"Bearer {second}"}
    assert client.put(f"/api/trajectories/{ids[1]}/label", json={"success": True}, headers=auth).status_code == 200
    assert client.put(f"/api/trajectories/{ids[1]}/label", json={"success": False, "note": "no"},
                      headers=ben).status_code == 200

    response = client.post("/api/exports", json={"runs": [run.id], "name": "pan-run"}, headers=auth)
    assert response.status_code == 202, response.text
    job = response.json()
    assert (job["kind"], job["params"]) == ("export_lerobot", {"runs": [run.id], "video": False, "name": "pan-run"})
    events = read_events(client, auth, job["id"])
    progress = [data for kind, data in events if kind == "progress" and data.get("kind") == "export"]
    assert [(data["done"], data["total"], data["fraction"]) for data in progress] == [(1, 3, 1 / 3), (2, 3, 2 / 3), (3, 3, 1.0)]
    assert events[-1] == ("job", {"job_id": job["id"], "kind": "export_lerobot", "run_id": None, "status": "finished",
                                  "error": None})
    result = client.get(f"/api/jobs/{job['id']}", headers=auth).json()["result"]
    assert (result["episodes"], result["name"], result["archive"]) == (3, "pan-run", f"exports/job-{job['id']}/pan-run.tar")

    assert anonymous.get(f"/api/exports/{job['id']}/archive").status_code == 401
    download = client.get(f"/api/exports/{job['id']}/archive", headers=auth)
    assert download.status_code == 200
    assert download.headers["content-type"] == "application/x-tar"
    assert 'filename="pan-run.tar"' in download.headers["content-disposition"]
    with tarfile.open(fileobj=io.BytesIO(download.content)) as tar:
        members = tar.getmembers()
        assert all(m.isfile() and m.name.startswith("pan-run/") and ".." not in m.name.split("/") for m in members)
        assert "pan-run/meta/info.json" in {m.name for m in members}
        tar.extractall(tmp_path / "download", filter="data")
    labels = {1: [{"labeller": "ben", "success": False, "note": "no"}, {"labeller": "operator", "success": True, "note": ""}]}
    features = {"observation.images.policy": [r.frames for r in records], "observation.state": [r.proprio for r in records],
                "action": [np.vstack([r.actions, np.zeros((1, 7), np.float32)]) for r in records],
                "observation.change": [r.change.astype(np.uint8) for r in records],
                "next.done": [np.arange(5) == 4 for _ in records]}
    metadata = [{"alan/trajectory_id": ids[i], "alan/oracle_success": i == 2, "alan/phase": "explore"} for i in range(3)]
    validate(tmp_path / "download" / "pan-run", write_expected(tmp_path / "expected.npz", features,
                                                               ["explore the pan in kitchen1"] * 3, metadata))
    info = json.loads((tmp_path / "download/pan-run/meta/info.json").read_text())
    assert info["alan"]["runs"][0]["id"] == run.id
    import pyarrow.parquet as pq

    rows = pq.read_table(tmp_path / "download/pan-run/meta/episodes/chunk-000/file-000.parquet").to_pylist()
    stored = [[{k: label[k] for k in ("labeller", "success", "note")} for label in row["alan/labels"]] for row in rows]
    assert stored == [[], labels[1], []]


def test_bad_export_requests_are_refused(client, auth, lab, anonymous):
    run, _, _ = _run_with_trajectories(lab, count=1)
    with lab.sessions() as session:
        empty = crud.create_run(session, kitchen="kitchen1", target="pan", method="ec", preset="smoke")
    assert anonymous.post("/api/exports", json={"runs": [run.id]}).status_code == 401
    missing = client.post("/api/exports", json={"runs": [run.id, 987654]}, headers=auth)
    assert (missing.status_code, missing.json()) == (404, {"detail": "no run with id 987654"})
    nothing = client.post("/api/exports", json={"runs": [empty.id]}, headers=auth)
    assert nothing.status_code == 422 and "no stored trajectories" in nothing.json()["detail"]
    for body in ({"runs": []}, {"runs": [run.id], "name": "../../etc"}, {"runs": [run.id], "out": "/tmp/x"},
                 {"runs": [run.id, run.id]}, {"runs": ["x"]}):
        refused = client.post("/api/exports", json=body, headers=auth)
        assert refused.status_code == 422, (body, refused.text)
        assert "detail" in refused.json()
    assert client.get("/api/jobs", params={"kind": "export_lerobot"}, headers=auth).json() == []


def test_only_a_finished_export_has_an_archive(client, auth, lab, gate):
    other = lab.jobs.submit(gate.name, {})
    assert client.get(f"/api/exports/{other}/archive", headers=auth).status_code == 404
    gate.release.set()
    assert client.get("/api/exports/555555/archive", headers=auth).json() == {"detail": "no job with id 555555"}
    failed = lab.jobs.submit("export_lerobot", {"runs": [31337]})
    lab.jobs.wait(failed, timeout=WAIT)
    job = client.get(f"/api/jobs/{failed}", headers=auth).json()
    assert job["status"] == "failed" and "no run with id 31337" in job["error"]
    conflict = client.get(f"/api/exports/{failed}/archive", headers=auth)
    assert conflict.status_code == 409 and "failed" in conflict.json()["detail"]
