"""benchmarks/what_moved.py: each explored trajectory of a stored run split by what it moved."""

import csv

import numpy as np
import pytest

from benchmarks.what_moved import COLUMNS, GROUPS, classify, main, moved_rows
from core.kitchen import layout


def _states(**moves: float) -> np.ndarray:
    """kitchen1's object states over two steps (cabinet 1, knife 7, pan 7), the second moved as given (door in rad,
    the free bodies along x in metres)."""
    start = np.zeros(15)
    start[4] = start[11] = 1.0  # unit quaternions
    later = start.copy()
    later[0] += moves.get("cabinet", 0.0)
    later[1] += moves.get("knife", 0.0)
    later[8] += moves.get("pan", 0.0)
    return np.stack([start, later])


def test_a_trajectory_is_the_targets_when_the_target_moved_else_another_objects_else_nothing():
    assert classify("kitchen1", "knife", _states(knife=0.03, pan=0.2)) == ("target_moved", ["pan"])
    assert classify("kitchen1", "knife", _states(knife=0.005, pan=0.2, cabinet=0.05)) == ("other_only", ["cabinet", "pan"])
    assert classify("kitchen1", "knife", _states(knife=0.005, cabinet=0.01)) == ("nothing", [])
    assert classify("kitchen1", "cabinet", _states(cabinet=0.03)) == ("target_moved", [])


def test_a_stored_runs_rows_count_its_explored_trajectories_by_what_they_moved(explored, tmp_path):
    engine, store, run_id, _, data_dir = explored
    trajectories = [store.load(run_id, index) for index in range(store.count(run_id))]
    first = next(index for index, t in enumerate(trajectories) if t.phase == "explore")
    explored_ones = trajectories[first:]
    assert all(t.phase == "explore" for t in explored_ones)
    groups = [classify("kitchen1", "cabinet", t.object_state)[0] for t in explored_ones]
    (row,) = moved_rows(engine, finished_only=False)
    assert row["explored"] == len(explored_ones) and row["first"] == first
    assert [row[name] for name in GROUPS] == [groups.count(name) for name in GROUPS]
    for name in GROUPS:
        change = [float(t.change_sum.sum()) for t, group in zip(explored_ones, groups, strict=True) if group == name]
        if change:
            assert row[f"change_{name}_mean"] == pytest.approx(np.mean(change), rel=1e-5)
        else:
            assert np.isnan(row[f"change_{name}_mean"])
    # Blocks partition the run, in order.
    blocks = moved_rows(engine, finished_only=False, block=2)
    assert sum(block["explored"] for block in blocks) == row["explored"]
    assert [block["first"] for block in blocks] == [row["first"] + 2 * n for n in range(len(blocks))]
    assert sum(block["target_moved"] for block in blocks) == row["target_moved"]

    out = tmp_path / "moved.csv"
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(out), "--all"]) == 0
    (written,) = list(csv.DictReader(open(out)))
    assert tuple(written) == COLUMNS and int(written["explored"]) == row["explored"]
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(tmp_path / "finished.csv")]) == 0
    assert list(csv.DictReader(open(tmp_path / "finished.csv"))) == [], "an unfinished run is left out by default"
    # Several stores, one after the other.
    assert main(["--db", str(data_dir / "alan.db"), str(data_dir / "alan.db"), "--out", str(out), "--all"]) == 0
    assert len(list(csv.DictReader(open(out)))) == 2
    with pytest.raises(SystemExit, match="no database"):
        main(["--db", str(tmp_path / "absent.db")])
    with pytest.raises(SystemExit, match="at least 1"):
        main(["--db", str(data_dir / "alan.db"), "--block", "0"])


def test_the_tolerances_cover_every_kind_of_object():
    assert {item.kind for item in layout.OBJECTS.values()} <= set(layout.MOVED_TOLERANCE)
