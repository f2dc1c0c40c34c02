"""benchmarks/dense_figures.py and benchmarks/model_transfer.py read a real explored run back from the store."""

import csv

import numpy as np
import pytest

from benchmarks.dense_figures import COLUMNS, dense_rows, main


def test_dense_figures_of_a_stored_run_agree_with_its_trajectories(explored, tmp_path):
    from storage import crud
    from storage.crud import TrajectoryFilter
    from storage.db import session_factory

    engine, _, run_id, _, data_dir = explored
    rows = dense_rows(engine, finished_only=False)
    assert len(rows) == 1
    row = rows[0]
    with session_factory(engine)() as session:
        explored_count = crud.count_trajectories(session, TrajectoryFilter(run_id=run_id, phase="explore"))
        wins = crud.count_trajectories(session, TrajectoryFilter(run_id=run_id, phase="explore", success=True))
        run = crud.get_run(session, run_id)
        schedule = run.config["schedule"]
    assert (row["method"], row["target"], row["explored"], row["successes"]) == ("alan", "cabinet", explored_count, wins)
    assert 0.0 <= row["target_motion_median"] <= row["target_motion_max"] and row["target_motion_mean"] <= row["target_motion_max"]
    assert row["allowance"] == schedule["pretrain_updates"] + schedule["updates_per_trajectory"] * (explored_count - 1)
    assert isinstance(row["acting_updates"], int) and 0 <= row["acting_updates"] <= row["allowance"] + schedule["publish_every"]
    assert np.isfinite(row["change_sum_mean"])
    assert row["run"] == run_id
    first = dense_rows(engine, finished_only=False, explored=1)[0]
    assert first["explored"] == 1 and first["allowance"] == schedule["pretrain_updates"]
    assert first["target_motion_max"] <= row["target_motion_max"]

    out = tmp_path / "dense.csv"
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(out), "--all"]) == 0
    with open(out) as handle:
        written = list(csv.DictReader(handle))
    assert tuple(written[0]) == COLUMNS and int(written[0]["explored"]) == explored_count
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(tmp_path / "finished.csv")]) == 0
    assert len(list(csv.DictReader(open(tmp_path / "finished.csv")))) == 0, "an unfinished run is left out by default"


def test_model_transfer_trains_both_variants_on_a_stored_run_and_scores_its_explored_trajectories(explored):
    from benchmarks.model_transfer import transfer
    from storage.store import TrajectoryStore

    engine, _, run_id, _, data_dir = explored
    store = TrajectoryStore(engine)
    explored_count = sum(store.load(run_id, i).phase == "explore" for i in range(store.count(run_id)))
    result = transfer(data_dir, run_id, [run_id], updates=3, eval_every=2, variants=["base", "start"])  # smoke frames are too small for the patch stem
    assert set(result["variants"]) == {"base", "start"}
    for curve in result["variants"].values():
        assert [point["updates"] for point in curve] == [2, 3]
        test = curve[-1]["test"][str(run_id)]
        assert test["trajectories"] == explored_count
        assert np.isfinite(test["realised_change_mean"]) and np.isfinite(test["imagined_change_mean"])


def test_arm_summary_averages_an_arms_seeds_with_their_interval(explored, tmp_path):
    from benchmarks.dense_figures import arm_summary, write_csv

    engine = explored[0]
    row = dense_rows(engine, finished_only=False)[0]
    rows = [{**row, "seed": seed, "name": f"dev-{seed}-{arm}", "successes": wins}
            for seed, arm, wins in ((10, "start", 1), (11, "start", 3), (10, "current", 0))]
    write_csv(rows, tmp_path / "arms.csv")
    summary = arm_summary(tmp_path / "arms.csv")
    assert set(summary) == {"start", "current"} and summary["start"]["seeds"] == [10, 11]
    wins = summary["start"]["successes"]
    assert (wins.mean, wins.low, wins.high, wins.n) == (2.0, 1.0, 3.0, 2)
    assert summary["current"]["successes"].n == 1


def test_cells_summarise_each_object_and_method_over_its_seeds(explored, tmp_path):
    from benchmarks.dense_figures import CELL_COLUMNS, CELL_FIGURES, write_csv

    row = dense_rows(explored[0], finished_only=False)[0]
    rows = [{**row, "preset": "paper", "target": target, "method": method, "seed": seed, "successes": wins,
             "target_motion_mean": motion}
            for target, method, seed, wins, motion in (("knife", "random", 1, 2, 0.30), ("knife", "random", 0, 1, 0.10),
                                                       ("cabinet", "alan", 0, 4, 0.20), ("knife", "alan", 0, 0, 0.05))]
    write_csv(rows, tmp_path / "dense.csv")
    out = tmp_path / "cells.csv"
    assert main(["--out", str(tmp_path / "dense.csv"), "--cells", str(out)]) == 0
    with open(out, newline="") as handle:
        cells = list(csv.DictReader(handle))
    assert tuple(cells[0]) == CELL_COLUMNS and len(cells) == 3 * len(CELL_FIGURES)
    # Fig. 7's order (cabinet, knife; then ALAN before random), seeds in order, each figure over its seeds.
    assert [(c["target"], c["method"], c["seeds"]) for c in cells[::len(CELL_FIGURES)]] == [
        ("cabinet", "alan", "0"), ("knife", "alan", "0"), ("knife", "random", "0 1")]
    random = {c["figure"]: c for c in cells if c["method"] == "random"}
    assert (random["successes"]["mean"], random["successes"]["low"], random["successes"]["high"]) == (
        "1.500", "1.000", "2.000")
    assert (random["target_motion_mean"]["mean"], random["target_motion_mean"]["low"],
            random["target_motion_mean"]["high"]) == ("0.200", "0.100", "0.300")
    with pytest.raises(SystemExit, match="--cells reads the CSV named by --out"):
        main(["--out", str(tmp_path / "none.csv"), "--cells", str(out)])
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path / "dense.csv")])  # no --db and nothing to read back


def test_a_store_at_an_older_revision_is_read_as_it_is(tmp_path):
    # A grid's store, made by a frozen checkout before runs recorded their operator (0003): read-only, never migrated.
    from storage.db import make_engine, upgrade

    engine = make_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    upgrade(engine, "0002")
    now = "2026-12-18 00:00:00"
    with engine.begin() as connection:
        connection.exec_driver_sql(
            "INSERT INTO runs (name, kitchen, target, method, preset, seed, config, status, progress, created_at, "
            "updated_at) VALUES ('old', 'kitchen1', 'cabinet', 'lexa', 'paper', 2, "
            f"'{{\"schedule\": {{\"pretrain_updates\": 200, \"updates_per_trajectory\": 10, \"publish_every\": 5}}}}', 'finished', 1, '{now}', '{now}')")
        for index, (success, motion) in enumerate(((0, 0.1), (1, 0.4))):
            connection.exec_driver_sql(
                "INSERT INTO trajectories (run_id, \"index\", phase, length, height, width, change_total, success, "
                f"events, info, created_at) VALUES (1, {index}, 'explore', 20, 128, 128, 5, {success}, '{{}}', "
                f"'{{\"target_motion\": {motion}, \"weights_version\": 3}}', '{now}')")
    engine.dispose()
    out = tmp_path / "dense.csv"
    assert main(["--db", str(tmp_path / "alan.db"), "--out", str(out)]) == 0
    (row,) = list(csv.DictReader(open(out)))
    assert (row["method"], row["seed"], row["explored"], row["successes"]) == ("lexa", "2", "2", "1")
    assert float(row["target_motion_max"]) == 0.4
