"""benchmarks/term_spreads.py: the two terms' spreads read back per block of a stored ALAN run."""

import csv

import numpy as np
import pytest
import sqlalchemy as sa

from benchmarks.term_spreads import COLUMNS, main, spread_rows
from server.cli import main as cli


@pytest.fixture
def alan_run(tmp_path, monkeypatch, install_segmenter):
    """A smoke ALAN run made by ``alan explore`` (which records the planner's metrics): (engine, run id, data dir)."""
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    monkeypatch.delenv("ALAN_DB_URL", raising=False)
    monkeypatch.setenv("MUJOCO_GL", "egl")
    install_segmenter(tmp_path)
    assert cli(["explore", "--preset", "smoke", "--trajectories", "5", "--method", "alan"]) == 0
    engine = sa.create_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    yield engine, 1, tmp_path
    engine.dispose()


def test_each_blocks_ratio_is_the_median_of_its_trajectories_ratios(alan_run, tmp_path):
    engine, run_id, data_dir = alan_run
    with engine.connect() as connection:
        explored_indices = [index for (index,) in connection.exec_driver_sql(
            "SELECT \"index\" FROM trajectories WHERE run_id = ? AND phase = 'explore' ORDER BY \"index\"", (run_id,))]
        metric = {(name, step): value for name, step, value in connection.exec_driver_sql(
            "SELECT name, step, value FROM metrics WHERE run_id = ? AND name LIKE 'plan/spread_%'", (run_id,))}
        weight = float(connection.execute(sa.text("SELECT json_extract(config, '$.planner.weights.change_disagreement') "
                                                  "FROM runs WHERE id = :id"), {"id": run_id}).scalar_one())
    # A trajectory's metrics are logged at its stored count, index + 1; a trajectory whose plans logged no
    # spreads has no ratio.
    ratios = {index: metric["plan/spread_change", index + 1] / (weight * metric["plan/spread_change_disagreement", index + 1])
              for index in explored_indices if ("plan/spread_change", index + 1) in metric}
    assert ratios, "the fixture's explored trajectories log the spreads"
    per_trajectory = spread_rows(engine, block=1)
    assert [row["first"] for row in per_trajectory] == sorted(ratios)
    assert np.allclose([row["median_ratio"] for row in per_trajectory], [ratios[index] for index in sorted(ratios)])
    (whole,) = spread_rows(engine, block=len(explored_indices))
    assert whole["trajectories"] == len(ratios) and np.isclose(whole["median_ratio"], np.median(list(ratios.values())))

    out = tmp_path / "out" / "spreads.csv"
    out.parent.mkdir()
    assert main(["--db", str(data_dir / "alan.db"), "--block", "1", "--out", str(out)]) == 0
    written = list(csv.DictReader(open(out)))
    assert tuple(written[0]) == COLUMNS and len(written) == len(ratios)


def test_a_normalised_run_is_marked_since_its_raw_ratio_does_not_say_which_term_ranked(alan_run):
    engine, run_id, _ = alan_run
    assert {row["normalized"] for row in spread_rows(engine)} == {"false"}
    with engine.begin() as connection:
        connection.execute(sa.text("UPDATE runs SET config = json_set(config, '$.planner.weights.normalize', json('true')) "
                                   "WHERE id = :id"), {"id": run_id})
    assert {row["normalized"] for row in spread_rows(engine)} == {"true"}
