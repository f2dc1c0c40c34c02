"""benchmarks/warmup_check.py: whether two stores' runs share their random phase, trajectory by trajectory."""

import csv
import shutil

import pytest
import sqlalchemy as sa

from benchmarks.warmup_check import COLUMNS, main


def _copy(explored_run, folder):
    source, run_id, _ = explored_run
    shutil.copytree(source, folder)
    return folder / "alan.db", run_id


def _update(path, statement):
    from storage.db import make_engine

    engine = make_engine(f"sqlite:///{path}")
    with engine.begin() as connection:
        connection.execute(statement)
    engine.dispose()


def test_a_copy_shares_the_random_phase_and_a_changed_action_is_found_where_it_was_made(explored_run, tmp_path,
                                                                                         capsys):
    from storage.codecs import decode_array, encode_array
    from storage.models import Trajectory, TrajectoryArrays

    a, run_id = _copy(explored_run, tmp_path / "a")
    b, _ = _copy(explored_run, tmp_path / "b")
    out = tmp_path / "same.csv"
    assert main([str(a), str(b), "--out", str(out)]) == 0
    rows = list(csv.DictReader(open(out)))
    assert tuple(rows[0]) == COLUMNS and rows and all(row["identical"] == "1" for row in rows)
    random_count = len(rows)
    assert f"identical: {random_count} of {random_count}" in capsys.readouterr().out

    # One action of the second random trajectory moved by 0.25 in B: that index, and only it, differs, by 0.25.
    engine = sa.create_engine(f"sqlite:///{b}")
    with engine.connect() as connection:
        trajectory_id, actions = connection.execute(
            sa.select(Trajectory.id, TrajectoryArrays.actions).join(
                TrajectoryArrays, TrajectoryArrays.trajectory_id == Trajectory.id)
            .where(Trajectory.run_id == run_id, Trajectory.index == 1)).one()
    engine.dispose()
    changed = decode_array(actions).copy()
    changed[3, 0] = changed[3, 0] - 0.25 if changed[3, 0] > 0 else changed[3, 0] + 0.25
    _update(b, sa.update(TrajectoryArrays).where(TrajectoryArrays.trajectory_id == trajectory_id)
            .values(actions=encode_array(changed)))
    out = tmp_path / "changed.csv"
    assert main([str(a), str(b), "--out", str(out)]) == 1
    rows = list(csv.DictReader(open(out)))
    assert [row["index"] for row in rows if row["identical"] == "0"] == ["1"]
    assert float(next(row for row in rows if row["index"] == "1")["actions_max_diff"]) == pytest.approx(0.25, abs=1e-6)
    assert "the first at index 1" in capsys.readouterr().out


def test_a_store_of_several_runs_needs_the_run_named_and_runs_of_different_seeds_are_refused(explored_run, tmp_path):
    from storage.models import Run

    a, run_id = _copy(explored_run, tmp_path / "a")
    b, _ = _copy(explored_run, tmp_path / "b")
    _update(b, sa.insert(Run).values(kitchen="kitchen1", target="knife", method="random", preset="smoke", seed=0,
                                     config={}))
    with pytest.raises(SystemExit, match="2 runs in the store; name one"):
        main([str(a), str(b)])
    with pytest.raises(SystemExit, match="no run 99"):
        main([str(a), str(b), "--run-b", "99"])
    assert main([str(a), str(b), "--run-b", str(run_id)]) == 0
    _update(b, sa.update(Run).where(Run.id == run_id).values(seed=7))
    with pytest.raises(SystemExit, match=r"differ in seed \(0 against 7\)"):
        main([str(a), str(b), "--run-b", str(run_id)])
