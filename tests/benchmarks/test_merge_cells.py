"""benchmarks/merge_cells.py: finished wave cells join the committed results, unfinished ones are skipped."""

import csv
import shutil

import pytest
import sqlalchemy as sa

from benchmarks.dense_figures import COLUMNS as DENSE_COLUMNS
from benchmarks.merge_cells import main, merge_cells
from benchmarks.what_moved import COLUMNS as MOVED_COLUMNS
from core.reproduce.report import RunResult, merge_results


def _cell(explored_run, root, name, status="finished", row=True):
    """A cell folder holding a copy of the explored run's store, its status set, and its row when ``row``."""
    source, run_id, _ = explored_run
    cell = root / name
    cell.mkdir(parents=True)
    shutil.copy(source / "alan.db", cell / "alan.db")
    engine = sa.create_engine(f"sqlite:///{cell / 'alan.db'}")
    with engine.begin() as connection:
        connection.execute(sa.text("UPDATE runs SET status = :status WHERE id = :id"), {"status": status, "id": run_id})
    engine.dispose()
    if row:
        merge_results(cell / "exploration.csv", [RunResult("kitchen1", "cabinet", "alan", 0, "smoke", 4, 1, 12.0)])
    return cell


def _rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_a_finished_cell_replaces_its_own_rows_and_keeps_the_others(explored_run, tmp_path, capsys):
    results, dense = tmp_path / "exploration.csv", tmp_path / "dense.csv"
    moved, blocks = tmp_path / "moved.csv", tmp_path / "blocks.csv"
    merge_results(results, [RunResult("kitchen1", "cabinet", "alan", 0, "smoke", 4, 0, 99.0),
                            RunResult("kitchen1", "knife", "lexa", 1, "paper", 125, 4, 3000.0)])
    finished = _cell(explored_run, tmp_path / "wave", "cabinet-alan-0")
    running = _cell(explored_run, tmp_path / "wave", "knife-alan-2", status="running", row=False)

    assert main([str(finished), str(running), "--results", str(results), "--dense", str(dense), "--moved", str(moved),
                 "--moved-blocks", str(blocks)]) == 0
    out = capsys.readouterr().out
    assert f"merged {finished}" in out and f"not finished, skipped: {running}" in out
    rows = {(row["target"], row["method"], row["seed"], row["preset"]): row for row in _rows(results)}
    assert len(rows) == 2, "the cell replaced its own row and kept the other"
    assert (rows["cabinet", "alan", "0", "smoke"]["successes"], rows["cabinet", "alan", "0", "smoke"]["wall_s"]) == ("1", "12")
    assert rows["knife", "lexa", "1", "paper"]["successes"] == "4"
    figures = _rows(dense)
    assert len(figures) == 1 and tuple(figures[0]) == DENSE_COLUMNS
    assert (figures[0]["target"], figures[0]["method"], figures[0]["seed"]) == ("cabinet", "alan", "0")
    (per_run,) = _rows(moved)
    assert tuple(per_run) == MOVED_COLUMNS and int(per_run["explored"]) == int(figures[0]["explored"])
    assert sum(int(per_run[group]) for group in ("target_moved", "other_only", "nothing")) == int(per_run["explored"])
    assert [int(row["explored"]) for row in _rows(blocks)] == [int(per_run["explored"])], "fewer than 25: one block"
    # Merged again, the cell replaces its rows instead of adding to them.
    assert main([str(finished), "--results", str(results), "--dense", str(dense), "--moved", str(moved),
                 "--moved-blocks", str(blocks)]) == 0
    assert (len(_rows(results)), len(_rows(dense)), len(_rows(moved)), len(_rows(blocks))) == (2, 1, 1, 1)


def test_a_row_without_its_finished_run_in_the_store_writes_nothing(explored_run, tmp_path):
    results, dense = tmp_path / "exploration.csv", tmp_path / "dense.csv"
    cell = _cell(explored_run, tmp_path / "wave", "cabinet-alan-0", status="running")
    moved, blocks = tmp_path / "moved.csv", tmp_path / "blocks.csv"
    with pytest.raises(SystemExit, match="no finished run"):
        merge_cells([cell], results, dense, moved, blocks)
    assert not any(path.exists() for path in (results, dense, moved, blocks))


def test_a_cell_with_a_killed_session_takes_its_wall_time_from_its_log_and_store(explored_run, tmp_path):
    from datetime import datetime

    from benchmarks.merge_cells import logged_wall_s, sessions

    cell = _cell(explored_run, tmp_path / "wave", "cabinet-alan-0")
    engine = sa.create_engine(f"sqlite:///{cell / 'alan.db'}")
    with engine.begin() as connection:
        count = connection.execute(sa.text("SELECT count(*) FROM trajectories")).scalar()
        # Trajectories 0-1 stored by the first session (killed: no exit line), the rest by the second.
        moments = ["2026-12-23 21:40:00", "2026-12-23 22:10:30"] + [f"2026-12-24 00:1{n}:00" for n in
                                                                     range(count - 2)]
        for index, moment in enumerate(moments):
            connection.execute(sa.text('UPDATE trajectories SET created_at = :at WHERE "index" = :index'),
                               {"at": moment, "index": index})
    engine.dispose()
    # The tqdm bar leaves no newline before the next session's start line.
    log = ("2026-12-23T21:38:00Z start 07af3d3 \ntrajectories:  12%|##| 2/4 [00:00<?]"
           "2026-12-24T00:09:00Z start 07af3d3 \n...\n2026-12-24T00:19:00Z exit 0\n")
    (cell / "log").write_text(log)
    assert sessions(log) == [(datetime(2026, 12, 23, 21, 38), datetime(2026, 12, 24, 0, 9), True),
                             (datetime(2026, 12, 24, 0, 9), datetime(2026, 12, 24, 0, 19), False)]
    expected = 32 * 60 + 30 + 10 * 60  # the killed session to its last trajectory, the clean one start to exit
    assert logged_wall_s(cell) == expected
    results = tmp_path / "exploration.csv"
    merge_cells([cell], results, tmp_path / "dense.csv", tmp_path / "moved.csv", tmp_path / "blocks.csv")
    (row,) = _rows(results)
    assert row["wall_s"] == str(expected), "the log's figure replaces reproduce's (12 s)"
    # Sessions that all ended (an exit line, SIGTERM's 130 too) leave reproduce's figure; so does a missing log.
    (cell / "log").write_text("2026-12-23T21:38:00Z start x\n2026-12-23T22:00:00Z exit 130\n"
                              "2026-12-24T00:09:00Z start x\n2026-12-24T00:19:00Z exit 0\n")
    assert logged_wall_s(cell) is None
    merge_cells([cell], results, tmp_path / "dense.csv", tmp_path / "moved.csv", tmp_path / "blocks.csv")
    assert _rows(results)[0]["wall_s"] == "12"
    # A finished cell started again (the queue after a session's end) explores nothing: its session adds nothing.
    (cell / "log").write_text(log + "2026-12-24T03:00:00Z start 07af3d3 \n2026-12-24T03:00:52Z exit 0\n")
    assert logged_wall_s(cell) == expected
    (cell / "log").unlink()
    assert logged_wall_s(cell) is None


def test_a_goal_cells_trials_join_the_goal_results_only_when_its_store_holds_them(explored_run, tmp_path, capsys):
    from core.reproduce.report import GoalResult, merge_goal_results
    from storage import crud
    from storage.db import make_engine, session_factory

    _, run_id, _ = explored_run
    goals = tmp_path / "goals.csv"
    merge_goal_results(goals, [GoalResult("kitchen2", "fridge", "lexa", 1, "paper", 10, 4)])
    cell = _cell(explored_run, tmp_path / "goals14", "cabinet-alan-0", row=False)  # a copy: no exploration row
    merge_goal_results(cell / "goals.csv", [GoalResult("kitchen1", "cabinet", "alan", 0, "smoke", 3, 1)])
    engine = make_engine(f"sqlite:///{cell / 'alan.db'}")
    sessions = session_factory(engine)
    with sessions() as session:
        goal = crud.create_goal(session, kitchen="kitchen1", target="cabinet", source="captured", image_png=b"png")
        for trial, success in enumerate((True, False)):  # two of the row's three trials
            crud.add_goal_trial(session, goal_id=goal.id, run_id=run_id, trial=trial, oracle_success=success)
    with pytest.raises(SystemExit, match="counts 3 trials, its store holds 2 judged"):
        main([str(cell), "--goals", str(goals), "--results", str(tmp_path / "exploration.csv")])
    assert [row["method"] for row in _rows(goals)] == ["lexa"], "nothing written"
    with sessions() as session:
        crud.add_goal_trial(session, goal_id=goal.id, run_id=run_id, trial=2, oracle_success=False)
    engine.dispose()
    assert main([str(cell), "--goals", str(goals), "--results", str(tmp_path / "exploration.csv")]) == 0
    out = capsys.readouterr().out
    assert f"merged the goal trials of {cell}" in out and "not finished" not in out
    rows = {(row["target"], row["method"]): row for row in _rows(goals)}
    assert (rows["cabinet", "alan"]["trials"], rows["cabinet", "alan"]["successes"]) == ("3", "1")
    assert rows["fridge", "lexa"]["successes"] == "4", "the other rows are kept"
    assert not (tmp_path / "exploration.csv").exists(), "a goal cell adds no exploration row"
