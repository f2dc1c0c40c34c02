"""Reaching a stored goal at smoke scale on an explored run: retrieval, refinement, 10 stored trials."""

from __future__ import annotations

import numpy as np
import pytest

from core.goals import ReachConfig, load_run_context
from core.goals.goal import encode_png

pytestmark = pytest.mark.slow


def test_reach_end_to_end_at_smoke_scale_stores_ten_trials(explored):
    from server.services.reach import reach_stored_goal, stored_table
    from storage import crud
    from storage.db import session_factory

    engine, store, run_id, env, data_dir = explored
    run = load_run_context(run_id, store, data_dir=data_dir)
    assert len(run.trajectories) == store.count(run_id) == 4
    # The goal: the last frame of the run's third trajectory, with the object state there.
    source_index, source = run.trajectories[2]
    goal_image, goal_state = np.array(source.frames[-1]), np.array(source.object_state[-1])
    with session_factory(engine)() as session:
        goal_id = crud.create_goal(session, kitchen="kitchen1", target="cabinet", source="captured",
                                   image_png=encode_png(goal_image), object_state=goal_state.tolist()).id
    events = []
    summary = reach_stored_goal(engine, data_dir, goal_id, run_id, ReachConfig(features="pixels"),
                                progress=events.append)

    assert summary["trials"] == 10 and summary["method"] == "alan"
    retrieved = next(event for event in events if event["kind"] == "retrieved")
    assert retrieved["matches"][0] == {"index": source_index, "step": source.length, "distance": pytest.approx(0.0)}
    assert [event["done"] for event in events if event["kind"] == "trial"] == list(range(1, 11))
    with session_factory(engine)() as session:
        trials = crud.list_goal_trials(session, goal_id=goal_id, run_id=run_id)
        assert [trial.trial for trial in trials] == list(range(10))
        assert all(trial.oracle_success is not None and trial.trajectory_id is not None for trial in trials)
        assert sum(trial.oracle_success for trial in trials) == summary["oracle_successes"]
        reach_run = crud.get_run(session, summary["reach_run_id"])
        assert reach_run.config == {"reach": {"source_run": run_id, "goal_id": goal_id}}
        assert reach_run.status == "finished" and reach_run.method == "alan"
        table = stored_table(session)
    assert table["alan"]["cabinet"].trials == 10
    assert store.count(run_id) == 4, "trials never land in the exploration run"
    assert store.count(summary["reach_run_id"]) == 10
    stored = store.get(trials[0].trajectory_id)
    steps = source.length
    assert stored.phase == "goal" and stored.length == steps, "a trial lasts the run's episode length"
    assert stored.info["goal"]["goal_id"] == goal_id and stored.info["goal"]["rank"] == 0
    assert stored.info["goal"]["source_index"] == source_index
    assert stored.info["goal"]["source_phase"] == source.phase, "a trial names the phase its retrieval came from"
    assert stored.change.shape == (steps + 1, *source.change.shape[1:])
    # A second attempt must ask to replace the first one's trial rows.
    with pytest.raises(ValueError, match="already has 10 trials"):
        reach_stored_goal(engine, data_dir, goal_id, run_id, ReachConfig(features="pixels"))
