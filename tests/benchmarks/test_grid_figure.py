"""benchmarks/grid_figure.py: Fig. 7's layout from the committed results files alone."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from benchmarks.grid_figure import CURVE_COLUMNS, grid_curves, main
from core.reproduce.report import RESULT_COLUMNS

BLOCK_COLUMNS = ("kitchen", "target", "method", "seed", "preset", "first", "explored", "successes")


def write(path, columns, rows):
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        writer.writerows(rows)
    return path


@pytest.fixture
def files(tmp_path):
    results = write(tmp_path / "exploration.csv", RESULT_COLUMNS, [
        ("kitchen1", "knife", "alan", 0, "paper", 50, 1, 600), ("kitchen1", "knife", "alan", 1, "paper", 50, 3, 600),
        ("kitchen1", "cabinet", "lexa", 0, "paper", 50, 2, 600), ("kitchen1", "cabinet", "lexa", 1, "paper", 50, 4, 600),
        ("kitchen1", "knife", "random", 0, "paper", 50, 0, 600), ("kitchen1", "knife", "random", 1, "paper", 50, 2, 600),
        ("kitchen1", "knife", "alan", 0, "small", 10, 9, 60)])
    blocks = write(tmp_path / "blocks.csv", BLOCK_COLUMNS, [
        ("kitchen1", "knife", "alan", 0, "paper", 25, 25, 1), ("kitchen1", "knife", "alan", 0, "paper", 50, 25, 0),
        ("kitchen1", "knife", "alan", 1, "paper", 25, 25, 2), ("kitchen1", "knife", "alan", 1, "paper", 50, 25, 1),
        # random's seed 1 kept no blocks, so random is drawn at its endpoint only
        ("kitchen1", "knife", "random", 0, "paper", 25, 25, 0), ("kitchen1", "knife", "random", 0, "paper", 50, 25, 0)])
    return results, blocks


def test_curves_come_from_the_blocks_where_every_seed_kept_them_else_from_the_endpoint(files):
    results, blocks = files
    curves = {(curve.target, curve.method): curve for curve in grid_curves(results, blocks)}
    assert list(curves) == [("cabinet", "lexa"), ("knife", "alan"), ("knife", "random")], "Fig. 7's order"
    alan = curves["knife", "alan"]
    assert alan.resolution == "blocks" and alan.seeds == (0, 1)
    np.testing.assert_array_equal(alan.explored, [25, 50])
    np.testing.assert_allclose(alan.mean, [1.5, 2.0])  # seeds' cumulative successes: (1, 1) and (2, 3)
    # Two seeds: a resample's mean is the low seed's, the middle or the high seed's, so the 90 % band is their span.
    np.testing.assert_allclose(alan.low, [1.0, 1.0])
    np.testing.assert_allclose(alan.high, [2.0, 3.0])
    for key, successes in ((("cabinet", "lexa"), (2, 4)), (("knife", "random"), (0, 2))):
        curve = curves[key]
        assert curve.resolution == "endpoint"
        np.testing.assert_array_equal(curve.explored, [50])
        np.testing.assert_allclose(curve.mean, [np.mean(successes)])
        np.testing.assert_allclose([curve.low[0], curve.high[0]], successes)


def test_the_figure_and_its_points_are_written_and_disagreeing_blocks_refused(files, tmp_path):
    results, blocks = files
    out = tmp_path / "figure" / "grid.png"
    assert main(["--results", str(results), "--blocks", str(blocks), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(out.with_suffix(".csv"), newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == CURVE_COLUMNS
    assert [(row["target"], row["method"], row["explored"], row["mean"], row["resolution"]) for row in rows] == [
        ("cabinet", "lexa", "50", "3.000", "endpoint"), ("knife", "alan", "25", "1.500", "blocks"),
        ("knife", "alan", "50", "2.000", "blocks"), ("knife", "random", "50", "1.000", "endpoint")]

    wrong = write(tmp_path / "wrong.csv", BLOCK_COLUMNS, [
        ("kitchen1", "knife", "alan", 0, "paper", 25, 25, 2), ("kitchen1", "knife", "alan", 0, "paper", 50, 25, 0)])
    with pytest.raises(SystemExit, match="knife/alan seed 0: blocks count 50 explored and 2 successes, its row 50 and 1"):
        main(["--results", str(results), "--blocks", str(wrong), "--out", str(out)])
    with pytest.raises(SystemExit, match="no finished smoke runs"):
        main(["--results", str(results), "--blocks", str(blocks), "--out", str(out), "--preset", "smoke"])
    with pytest.raises(SystemExit, match="no results file"):
        main(["--results", str(tmp_path / "none.csv"), "--out", str(out)])


def test_chosen_seeds_draw_curves_where_the_seeds_left_out_kept_no_blocks(files, tmp_path):
    results, blocks = files
    # Random's seed 1 kept no blocks: all seeds give its endpoint, seed 0 alone its curve.
    curves = {(curve.target, curve.method): curve for curve in grid_curves(results, blocks, seeds=(0,))}
    assert list(curves) == [("cabinet", "lexa"), ("knife", "alan"), ("knife", "random")]
    random = curves["knife", "random"]
    assert random.resolution == "blocks" and random.seeds == (0,)
    np.testing.assert_allclose(random.mean, [0.0, 0.0])
    assert curves["knife", "alan"].seeds == (0,) and curves["cabinet", "lexa"].resolution == "endpoint"
    np.testing.assert_allclose(curves["cabinet", "lexa"].mean, [2.0])
    assert [curve.method for curve in grid_curves(results, blocks, seeds=(1,))] == ["lexa", "alan", "random"]

    out = tmp_path / "seed1.png"
    assert main(["--results", str(results), "--blocks", str(blocks), "--out", str(out), "--seeds", "1"]) == 0
    with open(out.with_suffix(".csv"), newline="") as handle:
        assert {row["seeds"] for row in csv.DictReader(handle)} == {"1"}
    with pytest.raises(SystemExit, match="no finished paper runs of seeds 7"):
        main(["--results", str(results), "--blocks", str(blocks), "--out", str(out), "--seeds", "7"])
