"""benchmarks/prediction_bias.py: the acting model's predicted change against the realised, per run, from the store."""

import csv

import numpy as np
import pytest
import sqlalchemy as sa

from benchmarks.prediction_bias import COLUMNS, PREDICTED, REALISED, main, prediction_figures, prediction_rows


def test_the_figures_of_known_pairs():
    figures = prediction_figures([2.0, 4.0, 6.0, 8.0], [1.0, 2.0, 3.0, 4.0])
    assert figures["predicted_mean"] == 5.0 and figures["realised_mean"] == 2.5 and figures["ratio"] == 2.0
    assert figures["pearson"] == pytest.approx(1.0) and figures["spearman"] == pytest.approx(1.0)
    # A monotone but curved relation: Spearman 1, Pearson below; reversed order: both negative.
    curved = prediction_figures([1.0, 2.0, 3.0, 100.0], [1.0, 2.0, 3.0, 4.0])
    assert curved["spearman"] == pytest.approx(1.0) and curved["pearson"] < 0.9
    assert prediction_figures([4.0, 3.0, 2.0, 1.0], [1.0, 2.0, 3.0, 4.0])["spearman"] == pytest.approx(-1.0)
    # Ties share their mean rank: [1, 1, 2] ranks as [0.5, 0.5, 2].
    tied = prediction_figures([1.0, 1.0, 2.0], [1.0, 2.0, 3.0])
    assert tied["spearman"] == pytest.approx(np.corrcoef([0.5, 0.5, 2.0], [0.0, 1.0, 2.0])[0, 1])
    # Nothing realised: no ratio; no spread or too few: no correlation.
    empty = prediction_figures([1.0, 2.0, 3.0], [0.0, 0.0, 0.0])
    assert np.isnan(empty["ratio"]) and np.isnan(empty["pearson"]) and np.isnan(empty["spearman"])
    assert np.isnan(prediction_figures([1.0, 2.0], [1.0, 3.0])["pearson"])
    with pytest.raises(ValueError, match="same 1-D shape"):
        prediction_figures([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="no trajectories"):
        prediction_figures([], [])


def test_a_stored_runs_rows_come_from_its_explored_trajectories_metrics(explored, tmp_path):
    """The loop writes each trajectory's figures at step index + 1; a random-phase trajectory's are left out."""
    import shutil

    _, store, run_id, _, data_dir = explored
    phases = [store.load(run_id, index).phase for index in range(store.count(run_id))]
    explored_ones = [index for index, phase in enumerate(phases) if phase == "explore"]
    copy = tmp_path / "bias.db"
    shutil.copy(data_dir / "alan.db", copy)
    engine = sa.create_engine(f"sqlite:///{copy}")
    predicted = {index: 10.0 * (index + 1) for index in range(len(phases))}
    realised = {index: 3.0 * (index + 1) + (index % 2) for index in range(len(phases))}
    with engine.begin() as connection:
        for index in range(len(phases)):
            for name, value in ((PREDICTED, predicted[index]), (REALISED, realised[index])):
                connection.execute(sa.text("insert into metrics (run_id, step, name, value, time) "
                                           "values (:run, :step, :name, :value, '2026-12-24 00:00:00')"),
                                   {"run": run_id, "step": index + 1, "name": name, "value": value})
    (row,) = prediction_rows(engine, finished_only=False)
    assert row["explored"] == len(explored_ones) and row["first"] == explored_ones[0]
    assert row["predicted_mean"] == pytest.approx(np.mean([predicted[index] for index in explored_ones]))
    assert row["realised_mean"] == pytest.approx(np.mean([realised[index] for index in explored_ones]))
    assert row["ratio"] == pytest.approx(row["predicted_mean"] / row["realised_mean"])
    blocks = prediction_rows(engine, finished_only=False, block=1)
    assert [block["first"] for block in blocks] == explored_ones
    assert prediction_rows(engine) == [], "an unfinished run is left out by default"
    engine.dispose()
    # A store whose runs recorded no prediction (random's) gives no row.
    bare = sa.create_engine(f"sqlite:///{data_dir / 'alan.db'}")
    assert prediction_rows(bare, finished_only=False) == []
    bare.dispose()
    out = tmp_path / "bias.csv"
    assert main(["--db", str(copy), "--out", str(out), "--all"]) == 0
    (written,) = list(csv.DictReader(open(out)))
    assert tuple(written) == COLUMNS and int(written["explored"]) == len(explored_ones)
    with pytest.raises(SystemExit, match="--block"):
        main(["--db", str(copy), "--block", "0"])
    with pytest.raises(SystemExit, match="no database"):
        main(["--db", str(tmp_path / "missing.db")])
