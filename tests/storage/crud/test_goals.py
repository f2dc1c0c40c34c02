"""Goals and goal trials."""

from __future__ import annotations

import numpy as np
import pytest
import sqlalchemy as sa

from storage import codecs, crud
from tests.storage.factories import make_trajectory


@pytest.fixture
def image_png(rng):
    return codecs.encode_png(rng.integers(0, 256, (16, 16, 3), dtype=np.uint8))


def test_create_list_get(session, sessions, image_png):
    uploaded = crud.create_goal(
        session, kitchen="kitchen1", target="cabinet", source="uploaded", image_png=image_png
    )
    captured = crud.create_goal(
        session,
        kitchen="kitchen2",
        target="pot",
        source="captured",
        image_png=image_png,
        name="pot on the left",
        object_state=[0.1, 0.2, 0.3],
        sim_state=b"\x00\x01",
    )
    with sessions() as other:
        loaded = crud.get_goal(other, captured.id)
        assert (loaded.name, loaded.object_state, loaded.sim_state) == (
            "pot on the left",
            [0.1, 0.2, 0.3],
            b"\x00\x01",
        )
        assert loaded.image_png == image_png
        assert [g.id for g in crud.list_goals(other)] == [captured.id, uploaded.id]
        assert [g.id for g in crud.list_goals(other, kitchen="kitchen1", target="cabinet")] == [uploaded.id]
    with pytest.raises(ValueError, match="source"):
        crud.create_goal(session, kitchen="kitchen1", target="pan", source="drawn", image_png=image_png)


def test_trials(session, store, run, rng, image_png):
    goal = crud.create_goal(
        session, kitchen="kitchen1", target="cabinet", source="uploaded", image_png=image_png
    )
    trajectory_id = store.append(run.id, 0, make_trajectory(rng, phase="goal"))
    trials = [
        crud.add_goal_trial(session, goal_id=goal.id, run_id=run.id, trial=trial, distance=0.5 + trial)
        for trial in (1, 0)
    ]
    crud.update_goal_trial(
        session, trials[1].id, trajectory_id=trajectory_id, oracle_success=True, human_success=False
    )
    listed = crud.list_goal_trials(session, goal_id=goal.id)
    assert [(t.trial, t.trajectory_id, t.oracle_success, t.human_success) for t in listed] == [
        (0, trajectory_id, True, False),
        (1, None, None, None),
    ]
    assert [t.trial for t in crud.get_goal(session, goal.id).trials] == [0, 1]
    assert len(crud.list_goal_trials(session, run_id=run.id)) == 2
    with pytest.raises(ValueError, match="goal_id"):
        crud.update_goal_trial(session, trials[0].id, goal_id=5)
    with pytest.raises(sa.exc.IntegrityError):
        crud.add_goal_trial(session, goal_id=goal.id, run_id=run.id, trial=0)
    session.rollback()
    assert crud.delete_goal(session, goal.id)
    assert crud.list_goal_trials(session) == []
