"""benchmarks/seed_power.py: the grid's comparisons paired by seed, with their sign-flip p-values."""

import csv

import pytest

from benchmarks.seed_power import COLUMNS, main, power_rows
from core.reproduce.report import RESULT_COLUMNS


def _results(path, rows):
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(RESULT_COLUMNS)
        for target, method, seed, successes, preset in rows:
            kitchen = "kitchen2" if target == "fridge" else "kitchen1"
            writer.writerow([kitchen, target, method, seed, preset, 125, successes, 100])
    return path


def test_rows_pair_the_seeds_both_methods_finished_and_test_each_direction(tmp_path):
    path = _results(tmp_path / "exploration.csv", [
        ("cabinet", "alan", 0, 4, "paper"), ("cabinet", "alan", 1, 4, "paper"), ("cabinet", "alan", 2, 18, "paper"),
        ("cabinet", "lexa", 0, 2, "paper"), ("cabinet", "lexa", 1, 0, "paper"), ("cabinet", "lexa", 2, 7, "paper"),
        ("cabinet", "ec", 1, 5, "paper"),  # one seed in common with alan
        ("fridge", "alan", 0, 0, "paper"), ("fridge", "alan", 1, 2, "paper"),
        ("fridge", "lexa", 0, 7, "paper"), ("fridge", "lexa", 1, 6, "paper"),
        ("cabinet", "alan", 0, 40, "small"), ("cabinet", "lexa", 0, 0, "small"),  # another preset: left out
        ("knife", "lexa", 0, 3, "paper"),  # no alan run on the knife: no row
    ])
    rows = power_rows(path)
    assert [(row["target"], row["against"]) for row in rows] == [("cabinet", "lexa"), ("cabinet", "ec"),
                                                                ("fridge", "lexa")]
    cabinet_lexa, cabinet_ec, fridge_lexa = rows
    assert cabinet_lexa["differences"] == "+2 +4 +11" and cabinet_lexa["mean"] == pytest.approx(17 / 3)
    assert cabinet_lexa["p_method_above"] == pytest.approx(1 / 8) and cabinet_lexa["p_against_above"] == 1.0
    assert cabinet_lexa["seeds_needed"] == 5
    assert cabinet_ec["seeds"] == "1" and cabinet_ec["differences"] == "-1" and cabinet_ec["seeds_needed"] == ""
    # LEXA above on both fridge seeds: the seeds needed are for that direction, the smallest p two seeds give is 1/4.
    assert fridge_lexa["differences"] == "-7 -4" and fridge_lexa["p_against_above"] == pytest.approx(1 / 4)
    assert fridge_lexa["seeds_needed"] == 5
    assert [row["against"] for row in power_rows(path, against=("ec",))] == ["ec"]

    out = tmp_path / "power.csv"
    assert main([str(path), "--out", str(out)]) == 0
    written = list(csv.DictReader(open(out)))
    assert tuple(written[0]) == COLUMNS and len(written) == 3 and written[0]["p_method_above"] == "0.1250"
    with pytest.raises(SystemExit, match="no results file"):
        main([str(tmp_path / "missing.csv")])
    with pytest.raises(SystemExit, match="no object where awr"):
        main([str(path), "--method", "awr"])
