"""The reproduction grid on Ray: a 2-cell smoke grid on a local 2-CPU cluster into a shared SQLite store, the same
content as the grid run in-process; the same grid into a PostgreSQL store; and a worker killed mid-cell survived."""

from __future__ import annotations

import csv
import json
import os
import signal
import threading
import time

import numpy as np
import pytest

from core.reproduce import ReproduceConfig

pytestmark = pytest.mark.slow

GRID = ReproduceConfig(preset="smoke", targets=("cabinet",), methods=("alan", "random"), seeds=1, reach=False)


def _stored(engine, run_id: int) -> list:
    """(index, id, actions, change) of every stored trajectory of the run, by index."""
    from storage import crud
    from storage.crud import TrajectoryFilter
    from storage.db import session_factory
    from storage.store import TrajectoryStore

    store = TrajectoryStore(engine)
    with session_factory(engine, read_only=True)() as session:
        rows = crud.list_trajectory_summaries(session, TrajectoryFilter(run_id=run_id), limit=1000)
        listed = sorted((row._mapping["index"], row.id) for row in rows)
    return [(index, row_id, store.load(run_id, index).actions, store.load(run_id, index).change)
            for index, row_id in listed]


def _statuses(engine) -> dict[str, str]:
    from storage import crud
    from storage.db import session_factory

    with session_factory(engine, read_only=True)() as session:
        return {run.name: run.status.value for run in crud.list_runs(session)}


def _rows(path) -> list[dict]:
    """The results CSV's rows without their wall time (which no two runs share)."""
    with open(path) as handle:
        return sorted(({k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(handle)),
                      key=lambda row: row["method"])


def test_a_smoke_grid_on_ray_stores_what_the_grid_run_here_stores(ray_cluster, lab_data):
    from core.explore import resolve
    from server.services.ray_grid import attempts
    from server.services.reproduce import run_reproduction

    local_dir, local_engine = lab_data("local")
    ray_dir, ray_engine = lab_data("ray")
    local = run_reproduction(local_engine, local_dir, GRID, local_dir / "out", results=local_dir / "exploration.csv")
    on_ray = run_reproduction(ray_engine, ray_dir, GRID, ray_dir / "out", results=ray_dir / "exploration.csv",
                              cluster=ray_cluster)

    assert set(on_ray["runs"]) == {"cabinet/alan/seed0", "cabinet/random/seed0"}
    assert on_ray["trajectories"] == local["trajectories"] == 2 * resolve("smoke").schedule.total_trajectories
    assert set(_statuses(ray_engine).values()) == {"finished"}
    manifest = json.loads((ray_dir / "out" / "manifest.json").read_text())
    assert all(entry["explored"] and entry["wall_s"] > 0 for entry in manifest["runs"].values())
    rows = _rows(ray_dir / "exploration.csv")
    assert rows == _rows(local_dir / "exploration.csv")
    assert [(row["method"], row["explored"]) for row in rows] == [("alan", "2"), ("random", "2")]
    # Each cell ran once, in a Ray worker rather than in this process.
    for name, run_id in on_ray["runs"].items():
        tried = attempts(ray_dir / "runs" / str(run_id))
        assert len(tried) == 1 and tried[0]["pid"] != os.getpid() and tried[0]["stored"] == 0, (name, tried)

    # Seeded alike, the cells act alike and see the same change, whichever machine ran them.
    for name, run_id in on_ray["runs"].items():
        here, there = _stored(local_engine, local["runs"][name]), _stored(ray_engine, run_id)
        assert [item[0] for item in there] == list(range(resolve("smoke").schedule.total_trajectories))
        for (index, _, actions, change), (_, _, local_actions, local_change) in zip(there, here, strict=True):
            assert np.array_equal(actions, local_actions), (name, index)
            assert np.array_equal(change, local_change), (name, index)


@pytest.mark.parametrize("db_url", ["postgresql"], indirect=True)
def test_a_smoke_grid_on_ray_writes_into_a_postgresql_store(ray_cluster, lab_data, db_url):
    from core.explore import resolve
    from server.services.reproduce import run_reproduction

    local_dir, local_engine = lab_data("local")
    ray_dir, ray_engine = lab_data("ray", db_url)
    assert ray_engine.dialect.name == "postgresql"
    local = run_reproduction(local_engine, local_dir, GRID, local_dir / "out", results=local_dir / "exploration.csv")
    on_ray = run_reproduction(ray_engine, ray_dir, GRID, ray_dir / "out", results=ray_dir / "exploration.csv",
                              cluster=ray_cluster)
    assert not (ray_dir / "alan.db").exists(), "the workers wrote to the PostgreSQL store, not a file of their own"
    assert set(_statuses(ray_engine).values()) == {"finished"}
    assert _rows(ray_dir / "exploration.csv") == _rows(local_dir / "exploration.csv")
    total = resolve("smoke").schedule.total_trajectories
    for name, run_id in on_ray["runs"].items():
        here, there = _stored(local_engine, local["runs"][name]), _stored(ray_engine, run_id)
        assert [item[0] for item in there] == list(range(total))
        for (_, _, actions, change), (_, _, their_actions, their_change) in zip(here, there, strict=True):
            np.testing.assert_array_equal(actions, their_actions)
            np.testing.assert_array_equal(change, their_change)


def test_a_worker_killed_mid_cell_is_retried_from_the_runs_checkpoint(ray_cluster, lab_data):
    from core.explore.checkpoint import load_checkpoint
    from server.services.ray_grid import attempts
    from server.services.reproduce import run_reproduction
    from storage.store import TrajectoryStore

    data_dir, engine = lab_data("killed")
    grid = ReproduceConfig(preset="smoke", targets=("cabinet",), methods=("alan",), seeds=1, trajectories=8,
                           reach=False)
    store, run_dir = TrajectoryStore(engine), data_dir / "runs" / "1"
    outcome: dict = {}

    def drive() -> None:
        try:
            outcome["summary"] = run_reproduction(engine, data_dir, grid, data_dir / "out",
                                                  results=data_dir / "exploration.csv", cluster=ray_cluster)
        except BaseException as error:
            outcome["error"] = error

    driver = threading.Thread(target=drive)
    driver.start()
    # The task writes its worker's pid as it begins; kill that worker once part of the run is stored
    # (in the explored phase: the trainer has a checkpoint to resume from).
    deadline = time.monotonic() + 240
    while not (attempts(run_dir) and store.count(1) >= 3):
        assert driver.is_alive() and time.monotonic() < deadline, outcome
        time.sleep(0.05)
    victim = attempts(run_dir)[0]["pid"]
    os.kill(victim, signal.SIGKILL)
    before = _stored(engine, 1)
    assert 3 <= len(before) < 8 and load_checkpoint(run_dir) is not None
    driver.join(timeout=300)
    assert not driver.is_alive() and "error" not in outcome, outcome

    tried = attempts(run_dir)
    assert [attempt["pid"] == victim for attempt in tried] == [True, False], tried
    # The retry began from what the killed attempt had stored: whole trajectories only, kept as they were.
    assert tried[1]["stored"] == len(before)
    after = _stored(engine, 1)
    assert [item[0] for item in after] == list(range(8)), "every index once: nothing partial, nothing twice"
    with engine.connect() as connection:
        frames = connection.exec_driver_sql(
            "SELECT t.length, (SELECT count(*) FROM frames f WHERE f.trajectory_id = t.id) FROM trajectories t").all()
    assert len(frames) == 8 and all(count == length + 1 for length, count in frames), frames
    assert [item[1] for item in after[:len(before)]] == [item[1] for item in before]
    assert _statuses(engine) == {"reproduce cabinet/alan/seed0": "finished"}
    assert load_checkpoint(run_dir)["stored"] == 8
    assert [(row["method"], row["explored"]) for row in _rows(data_dir / "exploration.csv")] == [("alan", "6")]


def _wait_for(client, path: str, done, timeout: float = 240.0) -> dict:
    """GET ``path`` until ``done(body)``; the last body."""
    deadline = time.monotonic() + timeout
    while True:
        body = client.get(path).json()
        if done(body):
            return body
        assert time.monotonic() < deadline, body
        time.sleep(0.5)


def test_a_reproduce_job_from_the_api_explores_on_the_labs_ray_cluster(ray_cluster, explorable):
    import dataclasses

    import ray

    from server.services.ray_grid import attempts

    from ..conftest import lab_client

    settings = dataclasses.replace(explorable, ray_address=ray.get_runtime_context().gcs_address)
    params = {"preset": "smoke", "targets": ["cabinet"], "methods": ["random"], "seeds": 1, "reach": False,
              "ray": True, "name": "on-ray"}
    with lab_client(settings) as client:
        started = client.post("/api/jobs", json={"kind": "reproduce", "params": params})
        assert started.status_code == 202, started.text
        job = _wait_for(client, f"/api/jobs/{started.json()['id']}",
                        lambda body: body["status"] in ("finished", "failed", "stopped"))
        assert job["status"] == "finished", job
        run_id = job["result"]["runs"]["cabinet/random/seed0"]
        assert client.get(f"/api/runs/{run_id}").json()["trajectory_count"] == 4
    tried = attempts(settings.data_dir / "runs" / str(run_id))
    assert len(tried) == 1 and tried[0]["pid"] != os.getpid(), "the exploration ran in a Ray worker"


def test_alan_reproduce_with_ray_writes_to_the_store_alan_db_url_names(ray_cluster, tmp_path, install_segmenter,
                                                                     monkeypatch, capsys):
    from server.cli import main
    from storage.db import make_engine

    data_dir, elsewhere = tmp_path / "data", tmp_path / "shared" / "grid.db"
    install_segmenter(data_dir)
    elsewhere.parent.mkdir()
    monkeypatch.setenv("ALAN_DATA", str(data_dir))
    monkeypatch.setenv("ALAN_DB_URL", f"sqlite:///{elsewhere}")
    # --ray with no address would start a local cluster; in this process it joins the module's.
    assert main(["reproduce", "--preset", "smoke", "--out", str(tmp_path / "out"), "--targets", "cabinet", "--methods",
                 "random", "--seeds", "1", "--no-reach", "--ray", "--results", str(tmp_path / "exploration.csv"),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert not (data_dir / "alan.db").exists(), "nothing went to the data directory's default store"
    engine = make_engine(f"sqlite:///{elsewhere}")
    assert _statuses(engine) == {"reproduce cabinet/random/seed0": "finished"}
    assert len(_stored(engine, summary["runs"]["cabinet/random/seed0"])) == 4 and summary["trajectories"] == 4
    assert [(row["method"], row["explored"]) for row in _rows(tmp_path / "exploration.csv")] == [("random", "2")]
    engine.dispose()


def test_the_workers_get_the_drivers_mkl_reproducibility_setting(monkeypatch):
    from server.services.cluster import WORKER_ENVIRONMENT, RayCluster

    monkeypatch.setenv("MKL_CBWR", "AUTO,STRICT")
    assert RayCluster().environment == {**WORKER_ENVIRONMENT, "MKL_CBWR": "AUTO,STRICT"}
    monkeypatch.delenv("MKL_CBWR")
    assert RayCluster().environment == WORKER_ENVIRONMENT
