"""The schema's own guarantees: uniqueness, foreign keys and their delete rules, timestamps, statuses."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone

import pytest
import sqlalchemy as sa

from storage import crud
from storage.models import Frame, Job, Label, LabelRevision, Run, Status, Trajectory, TrajectoryArrays
from tests.storage.factories import make_trajectory


def count(session, table) -> int:
    return session.scalar(sa.select(sa.func.count()).select_from(table))


def test_one_current_label_per_labeller_and_trajectory(session, store, run, rng):
    trajectory_id = store.append(run.id, 0, make_trajectory(rng))
    session.add(Label(trajectory_id=trajectory_id, labeller="ada", success=True))
    session.commit()
    session.add(Label(trajectory_id=trajectory_id, labeller="ada", success=False))
    with pytest.raises(sa.exc.IntegrityError):
        session.commit()
    session.rollback()
    session.add(Label(trajectory_id=trajectory_id, labeller="bob", success=False))
    session.commit()
    assert count(session, Label) == 2


def test_foreign_keys_are_enforced(session):
    session.add(
        Trajectory(
            run_id=404, index=0, phase="explore", length=1, height=1, width=1, change_total=0.0, success=False
        )
    )
    with pytest.raises(sa.exc.IntegrityError, match="(?i)foreign key"):
        session.commit()


def test_deleting_a_trajectory_takes_its_arrays_frames_and_labels(session, store, run, rng):
    trajectory_id = store.append(run.id, 0, make_trajectory(rng, steps=3))
    keep = store.append(run.id, 1, make_trajectory(rng, steps=3))
    crud.set_label(session, trajectory_id, "ada", True)
    goal = crud.create_goal(
        session, kitchen="kitchen1", target="cabinet", source="uploaded", image_png=b"png"
    )
    trial = crud.add_goal_trial(session, goal_id=goal.id, run_id=run.id, trial=0, trajectory_id=trajectory_id)
    session.execute(sa.delete(Trajectory).where(Trajectory.id == trajectory_id))
    session.commit()
    assert (count(session, TrajectoryArrays), count(session, Frame)) == (1, 4)
    assert (count(session, Label), count(session, LabelRevision)) == (0, 0)
    session.refresh(trial)
    assert trial.trajectory_id is None  # the trial stays, its trajectory is gone
    assert session.get(Trajectory, keep) is not None


def test_deleting_a_run_keeps_its_jobs_without_it(session, run):
    job = crud.create_job(session, "explore", run_id=run.id)
    crud.delete_run(session, run.id)
    session.refresh(job)
    assert job.run_id is None


def test_timestamps_are_aware_utc(session, sessions, run):
    elsewhere = datetime(2026, 1, 2, 3, 4, 5, tzinfo=timezone(timedelta(hours=2)))
    crud.update_run(session, run.id, status=Status.RUNNING)
    session.get(Run, run.id).started_at = elsewhere
    session.commit()
    with sessions() as other:
        started = other.get(Run, run.id).started_at
        assert started == elsewhere and started.tzinfo == UTC and started.hour == 1
    session.get(Run, run.id).finished_at = datetime(2026, 1, 2)
    with pytest.raises(sa.exc.StatementError, match="naive datetime"):
        session.commit()


def test_statuses_are_stored_as_their_lowercase_values(session, run):
    crud.create_job(session, "segmenter")
    crud.update_run(session, run.id, status=Status.INTERRUPTED)
    assert session.execute(sa.text("SELECT status FROM runs")).scalar_one() == "interrupted"
    assert session.execute(sa.text("SELECT status FROM jobs")).scalar_one() == "queued"
    assert session.scalar(sa.select(Job.status)) is Status.QUEUED
