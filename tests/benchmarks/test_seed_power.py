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


def test_the_preregistered_holm_verdict_over_chosen_seeds(tmp_path):
    # docs/science.md §41: ALAN above LEXA and above random on the cabinet over seeds 0-5, one family by Holm at 5 %.
    alan, lexa, random = [4, 4, 18, 6, 9, 5], [2, 0, 7, 1, 3, 2], [1, 2, 1, 7, 2, 1]
    rows = [("cabinet", "alan", seed, value, "paper") for seed, value in enumerate(alan)]
    rows += [("cabinet", "lexa", seed, value, "paper") for seed, value in enumerate(lexa)]
    rows += [("cabinet", "random", seed, value, "paper") for seed, value in enumerate(random)]
    rows += [("cabinet", "alan", 6, 0, "paper"), ("cabinet", "lexa", 6, 30, "paper")]  # a later seed: left out
    path = _results(tmp_path / "exploration.csv", rows)
    judged = power_rows(path, against=("lexa", "random"), seeds=tuple(range(6)), holm_alpha=0.05)
    by_other = {row["against"]: row for row in judged}
    # LEXA below on all six seeds: p = 1/64 <= 0.025. Random above on seed 3 (-1 against 6 others): p = 2/64 <= 0.05.
    assert by_other["lexa"]["seeds"] == "0 1 2 3 4 5" and by_other["lexa"]["p_method_above"] == pytest.approx(1 / 64)
    assert by_other["random"]["differences"] == "+3 +2 +17 -1 +7 +4"
    assert by_other["random"]["p_method_above"] == pytest.approx(2 / 64)
    assert by_other["lexa"]["holm"] == by_other["random"]["holm"] == "rejected"
    # Seed 6 counted: LEXA above by 30 there, the LEXA p grows past 0.025 and, the family stopping there, random's
    # comparison is kept too although its p alone is below 0.05.
    loose = {row["against"]: row for row in power_rows(path, against=("lexa", "random"), holm_alpha=0.05)}
    assert loose["lexa"]["seeds"] == "0 1 2 3 4 5 6" and loose["lexa"]["p_method_above"] > 0.025
    assert loose["random"]["p_method_above"] < 0.05 and loose["lexa"]["holm"] == loose["random"]["holm"] == "kept"
    assert "holm" not in power_rows(path)[0]

    out = tmp_path / "judged.csv"
    assert main([str(path), "--against", "lexa", "random", "--seeds", *map(str, range(6)), "--holm", "0.05",
                 "--out", str(out)]) == 0
    written = list(csv.DictReader(open(out)))
    assert tuple(written[0]) == COLUMNS + ("holm",) and [row["holm"] for row in written] == ["rejected", "rejected"]
    with pytest.raises(SystemExit):
        main([str(path), "--holm", "1.5"])
    with pytest.raises(SystemExit, match="on seeds 9"):
        main([str(path), "--seeds", "9"])
