"""A sampling fleet on Ray: ``alan explore --robots 2`` on a local 2-CPU cluster stores every trajectory once, from
both robots, each with the weights version it was acted with."""

from __future__ import annotations

import json

import pytest

pytestmark = pytest.mark.slow


def test_a_two_robot_smoke_fleet_stores_each_trajectory_once_from_both_robots(ray_cluster, lab_data, monkeypatch,
                                                                               capsys):
    import sqlalchemy as sa

    from core.explore.checkpoint import load_checkpoint
    from core.explore.fleet import robot_seed
    from server.cli import main
    from storage.models import Run, Trajectory
    from storage.store import TrajectoryStore

    data_dir, engine = lab_data("fleet")
    monkeypatch.setenv("ALAN_DATA", str(data_dir))
    # --ray names no address: the CLI would start a local cluster; in this process it joins the module's.
    assert main(["explore", "--preset", "smoke", "--method", "alan", "--trajectories", "8", "--robots", "2",
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)

    with engine.connect() as connection:
        rows = connection.execute(sa.select(Trajectory.index, Trajectory.phase, Trajectory.robot,
                                            Trajectory.weights_version, Trajectory.info)
                                  .order_by(Trajectory.index)).all()
        status = connection.execute(sa.select(Run.status)).scalar_one()
    assert [row.index for row in rows] == list(range(8)), "every index once"
    assert [row.phase for row in rows] == ["random"] * 2 + ["explore"] * 6
    per_robot = {robot: sum(row.robot == robot for row in rows) for robot in (0, 1)}
    assert min(per_robot.values()) >= 1 and sum(per_robot.values()) == 8, per_robot
    assert summary["robots"] == {str(robot): count for robot, count in per_robot.items()}
    assert summary["stored"] == 8 and status.value == "finished"
    # No two trajectories alike: each robot began from its own seed, each index drew its own actions.
    assert {row.info["robot_seed"] for row in rows} == {robot_seed(0, 0), robot_seed(0, 1)}
    store = TrajectoryStore(engine)
    actions = [store.load(1, index).actions.tobytes() for index in range(8)]
    assert len(set(actions)) == 8
    # The random phase acts with the initial weights (version 0); explored trajectories with trained ones,
    # never older than an earlier index's (versions only go up, indices go out in order).
    versions = [row.weights_version for row in rows]
    assert versions[:2] == [0, 0] and min(versions[2:]) >= 1 and versions == sorted(versions), versions
    assert [row.info["weights_version"] for row in rows] == versions
    assert summary["weights_versions"] == len(set(versions))
    assert 0 < summary["update_ratio"] <= summary["configured_update_ratio"]
    assert load_checkpoint(data_dir / "runs" / "1")["stored"] == 8


def test_a_fleet_explores_only_a_new_run(capsys):
    from server.cli import main

    with pytest.raises(SystemExit, match="a new run"):
        main(["explore", "--robots", "2", "--resume", "1"])
    with pytest.raises(SystemExit, match="give --robots"):
        main(["explore", "--ray", "auto"])


def test_a_fleet_run_started_from_the_api_samples_on_the_labs_ray_cluster(ray_cluster, explorable):
    import dataclasses
    import time

    import ray

    from ..conftest import lab_client

    settings = dataclasses.replace(explorable, ray_address=ray.get_runtime_context().gcs_address)
    body = {"kitchen": "kitchen1", "target": "cabinet", "method": "random", "preset": "smoke", "trajectories": 6,
            "robots": 2}
    with lab_client(settings) as client:
        created = client.post("/api/runs", json=body)
        assert created.status_code == 201, created.text
        run_id = created.json()[0]["id"]
        deadline = time.monotonic() + 240
        while (run := client.get(f"/api/runs/{run_id}").json())["status"] not in ("finished", "failed", "stopped"):
            assert time.monotonic() < deadline, run
            time.sleep(0.5)
    assert run["status"] == "finished" and run["trajectory_count"] == 6 and run["robots"] == 2, run
    assert sorted(robot["robot"] for robot in run["robot_counts"]) == [0, 1]
    assert sum(robot["trajectories"] for robot in run["robot_counts"]) == 6
