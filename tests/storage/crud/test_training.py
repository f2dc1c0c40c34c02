"""Checkpoints and metric series."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from storage import crud


def test_checkpoints(session, run):
    crud.add_checkpoint(session, run.id, 20, "runs/1/step-20.pt", {"loss/model": 1.5})
    crud.add_checkpoint(session, run.id, 10, "runs/1/step-10.pt")
    assert [c.step for c in crud.list_checkpoints(session, run.id)] == [10, 20]
    latest = crud.latest_checkpoint(session, run.id)
    assert (latest.step, latest.path, latest.metrics) == (20, "runs/1/step-20.pt", {"loss/model": 1.5})
    with pytest.raises(sa.exc.IntegrityError):
        crud.add_checkpoint(session, run.id, 20, "again.pt")
    session.rollback()
    assert crud.latest_checkpoint(session, 999) is None


def test_metric_series(session, run):
    other = crud.create_run(session, kitchen="kitchen1", target="pan", method="ec", preset="smoke")
    points = [(step, "loss/model", 10.0 - step) for step in range(5)] + [
        (step, "explore/change", step) for step in (0, 2)
    ]
    assert crud.append_metrics(session, run.id, points) == 7
    crud.log_metrics(session, other.id, 0, {"loss/model": 3.0})
    assert crud.metric_names(session, run.id) == ["explore/change", "loss/model"]
    series = crud.metric_series(session, run.id, "loss/model")
    assert [(step, value) for step, value, _ in series] == [(s, 10.0 - s) for s in range(5)]
    assert series[0][2].tzinfo is not None
    assert [step for step, _, _ in crud.metric_series(session, run.id, "loss/model", after_step=2)] == [3, 4]
    many = crud.metric_series_many(session, [run.id, other.id], ["loss/model", "explore/change"])
    assert many[other.id] == {"loss/model": [(0, 3.0)], "explore/change": []}
    assert many[run.id]["explore/change"] == [(0, 0.0), (2, 2.0)]
    assert crud.append_metrics(session, run.id, []) == 0
