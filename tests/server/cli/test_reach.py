"""``alan reach`` at smoke scale on an explored run: uploaded and captured goals stored and reached, the table printed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.goals.goal import encode_png
from core.kitchen.oracle import judge

pytestmark = pytest.mark.slow


def test_the_cli_stores_an_uploaded_goal_reaches_it_and_prints_the_table(explored, tmp_path, capsys, monkeypatch):
    from server.cli import main
    from server.services.reach import stored_table
    from storage import crud
    from storage.db import session_factory

    engine, store, run_id, env, data_dir = explored
    monkeypatch.setenv("ALAN_DATA", str(data_dir))
    path = tmp_path / "my_goal.png"
    path.write_bytes(encode_png(np.array(store.load(run_id, 3).frames[4])))
    code = main(["reach", "--goal", str(path), "--run", str(run_id), "--features", "pixels", "--top", "1",
                 "--executions", "2", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 2 and summary["success_rate"] is None and summary["oracle_successes"] is None
    assert summary["matches"][0]["index"] == 3 and summary["matches"][0]["step"] == 4
    with session_factory(engine)() as session:
        goal = crud.get_goal(session, summary["goal_id"])
        assert goal.source == "uploaded" and goal.name == "my_goal.png" and goal.object_state is None
        trials = crud.list_goal_trials(session, goal_id=goal.id)
        assert [(trial.trial, trial.oracle_success) for trial in trials] == [(0, None), (1, None)]
        expected = stored_table(session)

    assert main(["reach", "--goal", "capture", "--run", str(run_id), "--features", "pixels", "--top", "1",
                 "--executions", "1", "--json"]) == 0
    captured = json.loads(capsys.readouterr().out)
    assert captured["trials"] == 1 and captured["oracle_successes"] in (0, 1)
    with session_factory(engine)() as session:
        goal = crud.get_goal(session, captured["goal_id"])
        start = store.load(run_id, 0).object_state[0]
        assert goal.source == "captured" and len(goal.object_state) == len(start)
        assert judge("cabinet", start, np.array(goal.object_state))["event"] == "opened", "the goal holds"
        assert crud.list_goal_trials(session, goal_id=goal.id)[0].oracle_success is not None
        expected = stored_table(session)
    with pytest.raises(SystemExit, match="neither a goal id"):
        main(["reach", "--goal", str(tmp_path / "missing.png"), "--run", str(run_id)])

    assert main(["reach", "--table", "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    assert table["alan"]["cabinet"]["trials"] == expected["alan"]["cabinet"].trials
    assert table["alan"]["cabinet"]["judged"] == expected["alan"]["cabinet"].judged
