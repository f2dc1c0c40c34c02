"""benchmarks/goal_trials.py: each goal trial beside the trajectory its retrieval started from."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from benchmarks.goal_trials import COLUMNS, SUMMARY_COLUMNS, main, summary_rows, trial_rows


def test_a_trial_is_read_with_the_exploration_run_its_retrieval_came_from(store_copy, tmp_path, capsys):
    from storage import crud
    from storage.db import session_factory

    folder, run_id, engine, store = store_copy.folder, store_copy.run_id, store_copy.engine, store_copy.store
    source = store.load(run_id, 1)
    with session_factory(engine)() as session:
        goal = crud.create_goal(session, kitchen="kitchen1", target="cabinet", source="captured", image_png=b"png",
                                object_state=[float(x) for x in source.object_state[-1]])
        # Reaching stores its trials under a run of its own; the GoalTrial row names the exploration run.
        reach_run = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke",
                                    config={}).id
    from core.kitchen.oracle import _target_slice

    states = np.repeat(np.asarray(source.object_state)[:1], len(source.object_state), axis=0)
    door = int(_target_slice("cabinet", np.arange(states.shape[1]))[0])
    states[5:, door] += 0.4  # the cabinet's door opened 0.4 rad in the trial, nothing else moved
    trial = dataclasses.replace(source, phase="goal", object_state=states, info={"goal": {
        "goal_id": goal.id, "trial": 0, "rank": 0, "source_index": 1, "matched_step": 7, "knn_distance": 0.125,
        "features": "pixels", "oracle_success": True}})
    trajectory_id = store.append(reach_run, 0, trial)
    with session_factory(engine)() as session:
        crud.add_goal_trial(session, goal_id=goal.id, run_id=run_id, trial=0, trajectory_id=trajectory_id,
                            oracle_success=True)
    engine.dispose()

    (row,) = trial_rows(folder)
    assert tuple(row) == COLUMNS
    assert (row["target"], row["method"], row["features"], row["trial"], row["source_index"]) == (
        "cabinet", "alan", "pixels", 0, 1)
    assert row["source_success"] is bool(source.success) and row["matched_step"] == 7
    assert row["source_phase"] == source.phase and source.phase in ("random", "explore")
    assert row["moved"] == "0.400" and row["knn_distance"] == "0.1250" and row["success"] is True
    door_angles = np.asarray(source.object_state)[:, door]
    assert float(row["source_moved"]) == pytest.approx(float(np.max(np.abs(door_angles - door_angles[0]))), abs=1e-3)
    trials_csv = tmp_path / "trials.csv"
    assert main([str(folder), "--out", str(trials_csv)]) == 0
    assert trials_csv.read_text().splitlines()[0] == ",".join(COLUMNS)
    assert main(["--summary", str(trials_csv)]) == 0
    header, line = capsys.readouterr().out.splitlines()
    random = int(source.phase == "random")
    assert header == ",".join(SUMMARY_COLUMNS)
    assert line == f"{folder},cabinet,alan,{row['seed']},pixels,1,1,{random},{random}"
    with pytest.raises(SystemExit, match="no store"):
        main([str(tmp_path / "none")])
    # Merging replaces this store's rows and keeps another store's.
    merged = tmp_path / "merged.csv"
    fresh = trials_csv.read_text().splitlines()[1]
    other, stale = fresh.replace(str(folder), "data/goals0/other", 1), fresh[:fresh.rindex(",")] + ",False"
    merged.write_text("\n".join([",".join(COLUMNS), stale, other]) + "\n")
    assert main([str(folder), "--merge", str(merged)]) == 0
    assert merged.read_text().splitlines() == [",".join(COLUMNS), other, fresh]
    assert main([str(folder), "--merge", str(merged)]) == 0, "merging again changes nothing"
    assert len(merged.read_text().splitlines()) == 3


def test_the_summary_counts_successes_that_replayed_the_random_phase_apart(tmp_path):
    def trial(store: str, phase: str, success: bool) -> dict[str, str]:
        return {"store": store, "target": "knife", "method": "ec", "seed": "1", "features": "change",
                "source_phase": phase, "success": str(success)}

    trials = [trial("a", "random", True), trial("a", "random", False), trial("a", "explore", True),
              trial("a", "explore", False), trial("b", "explore", False)]
    a, b = summary_rows(trials)
    assert (a["trials"], a["successes"], a["random_sources"], a["random_successes"]) == (4, 2, 2, 1)
    assert (b["store"], b["trials"], b["successes"], b["random_sources"], b["random_successes"]) == ("b", 1, 0, 0, 0)
    with pytest.raises(ValueError, match="neither random nor explore"):
        summary_rows([trial("a", "goal", True)])
    other = tmp_path / "other.csv"
    other.write_text("store,target\na,knife\n")
    with pytest.raises(SystemExit, match="are not goal_trials'"):
        main(["--summary", str(other)])
    with pytest.raises(SystemExit, match="no trials file"):
        main(["--summary", str(tmp_path / "none.csv")])
