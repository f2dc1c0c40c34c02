"""benchmarks/goal_retrieval.py: where goal reaching's kNN ranks the trajectories the oracle judged successes."""

from __future__ import annotations

import shutil

import cv2
import sqlalchemy as sa

from benchmarks.goal_retrieval import main, retrieval_rows


def test_a_goal_taken_from_a_stored_frame_retrieves_that_trajectory_first(store_copy, tmp_path, capsys):
    from storage import crud
    from storage.db import session_factory

    data_dir, run_id, engine, store = store_copy.folder, store_copy.run_id, store_copy.engine, store_copy.store
    chosen = store.count(run_id) - 1
    trajectory = store.load(run_id, chosen)
    frame = trajectory.frames[-1]
    with engine.begin() as connection:  # the chosen trajectory judged a success, every other one not
        connection.execute(sa.text("UPDATE trajectories SET events = json_set(events, '$.success', "
                                   "json(CASE WHEN \"index\" = :chosen THEN 'true' ELSE 'false' END)) "
                                   "WHERE run_id = :run"), {"chosen": chosen, "run": run_id})
    with session_factory(engine)() as session:
        ok, png = cv2.imencode(".png", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        assert ok
        goal = crud.create_goal(session, kitchen="kitchen1", target="cabinet", source="captured",
                                image_png=png.tobytes(), object_state=[float(x) for x in trajectory.object_state[-1]])
        crud.add_goal_trial(session, goal_id=goal.id, run_id=run_id, trial=0, oracle_success=False)
    engine.dispose()

    (row,) = retrieval_rows(data_dir, ["pixels"])
    assert (row["run"], row["goal"], row["features"], row["target"]) == (run_id, goal.id, "pixels", "cabinet")
    assert row["searched"] == store.count(run_id) and row["successes"] == 1
    assert row["best_success_rank"] == 1 and row["success_ranks"] == "1"
    assert row["top1"].startswith(f"{chosen} (success, step "), "a distance of 0 at the goal's own frame"
    assert row["top2"] and "no success" in row["top2"]
    (offset,) = row["success_offsets"].split()  # the chosen one's start, as far from rest as its top1 says
    assert float(offset) >= 0.0 and row["top1"].endswith(f", start {offset})")
    assert row["store"] == str(data_dir)
    assert main(["--data", str(data_dir), "--features", "pixels"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("store,run,goal,target") and len(lines) == 2
    out = tmp_path / "rows.csv"  # several stores into one file, a row each
    assert main(["--data", str(data_dir), str(data_dir), "--features", "pixels", "--out", str(out)]) == 0
    assert len(out.read_text().splitlines()) == 3


def test_capture_probes_a_store_that_never_reached_a_goal_without_writing_to_it(explored_run, tmp_path):
    source, run_id, _ = explored_run
    data_dir = tmp_path / "dev"
    shutil.copytree(source, data_dir)
    before = (data_dir / "alan.db").read_bytes()
    rows = retrieval_rows(data_dir, ["pixels", "change"], capture=True)
    assert [(row["run"], row["goal"], row["target"], row["features"]) for row in rows] == [
        (run_id, "captured", "cabinet", "pixels"), (run_id, "captured", "cabinet", "change")]
    assert all(row["searched"] >= 1 and row["top1"] for row in rows)
    engine = sa.create_engine(f"sqlite:///file:{data_dir / 'alan.db'}?mode=ro&uri=true")
    with engine.connect() as connection:
        assert connection.execute(sa.text("SELECT count(*) FROM goals")).scalar() == 0
    engine.dispose()
    assert (data_dir / "alan.db").read_bytes() == before, "the store is only read"
