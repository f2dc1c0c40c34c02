"""``alan explore``: creates the run row, explores into the store, records metrics and checkpoints."""

from __future__ import annotations

import json

from server.cli import main
from storage import crud
from storage.models import Status


def test_alan_explore_runs_a_smoke_run_into_the_store(lab, capsys):
    store, sessions, _ = lab
    code = main(["explore", "--preset", "smoke", "--method", "random", "--target", "cabinet",
                 "--trajectories", "3", "--seed", "2", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    run_id = summary["run_id"]
    assert summary["stored"] == store.count(run_id) == 3
    with sessions() as session:
        run = crud.get_run(session, run_id)
        assert run.status == Status.FINISHED and run.progress == 1.0
        assert run.config["schedule"]["random_trajectories"] + run.config["schedule"]["explore_trajectories"] == 3
        assert run.config["method"] == "random" and run.seed == 2
        names = crud.metric_names(session, run_id)
        assert {"loss/world_model", "explore/change_sum", "time/trajectory_s"} <= set(names)
        checkpoints = crud.list_checkpoints(session, run_id)
        assert [checkpoint.step for checkpoint in checkpoints] == [1, 2, 3]
