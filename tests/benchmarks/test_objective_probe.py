"""benchmarks/objective_probe.py replays a finished ALAN run's networks under other objective weightings."""

import csv

import numpy as np
import pytest

from benchmarks.objective_probe import WEIGHTINGS, main, probe, summarise


def test_each_weighting_plans_from_the_same_starts_with_the_runs_networks(explored, capsys, monkeypatch, tmp_path):
    from core.explore.checkpoint import run_dir

    _, _, run_id, _, data_dir = explored
    directory = run_dir(data_dir, run_id)
    result = probe(directory, starts=2, first_start=30_000, weightings=["current", "disagreement_only"], data_dir=data_dir)
    rows = result["rows"]
    assert [(row["weighting"], row["start"]) for row in rows] == [
        ("current", 30_000), ("current", 30_001), ("disagreement_only", 30_000), ("disagreement_only", 30_001)]
    assert all(row["group"] in ("target_moved", "other_only", "nothing") for row in rows)
    assert all(np.isfinite(row["change_sum"]) and row["motion"] >= 0 for row in rows)
    # The planner logged both terms' spreads under every weighting.
    assert all({"plan/spread_change", "plan/spread_change_disagreement"} <= set(row["metrics"]) for row in rows)
    table = summarise(rows)
    assert set(table) == {"current", "disagreement_only"}
    assert all(row["trajectories"] == 2 and row["target_moved"] + row["other_only"] + row["nothing"] == 2
               for row in table.values())
    assert result["updates"] > 0 and result["stored"] > 0
    # A trajectory depends on its weighting and start only, not on what ran before it in the process.
    (alone,) = probe(directory, starts=1, first_start=30_001, weightings=["current"], data_dir=data_dir)["rows"]
    after = rows[1]
    assert (alone["start"], alone["weighting"]) == (after["start"], after["weighting"])
    assert alone["change_sum"] == after["change_sum"] and alone["motion"] == after["motion"]
    assert alone["metrics"]["plan/score_mean"] == after["metrics"]["plan/score_mean"]

    monkeypatch.setenv("ALAN_DATA", str(data_dir))
    assert main(["--run-dir", str(directory), "--starts", "1", "--weightings", "current"]) == 0
    assert "kitchen1/cabinet current:" in capsys.readouterr().out
    out = tmp_path / "probe.csv"
    assert main(["--run-dir", str(directory), str(directory), "--starts", "1", "--first-start", "30001",
                 "--weightings", "current", "--out", str(out)]) == 0
    written = list(csv.DictReader(open(out)))
    assert [(row["weighting"], row["trajectories"], row["first_start"]) for row in written] == [("current", "1", "30001")] * 2
    # The same start as ``alone`` above: the CSV carries that trajectory's figures.
    assert float(written[0]["change_sum"]) == pytest.approx(alone["change_sum"], abs=1e-3)
    with pytest.raises(SystemExit, match="no run at"):
        main(["--run-dir", str(data_dir / "runs" / "absent")])
    with pytest.raises(SystemExit, match="at least 1"):
        main(["--run-dir", str(directory), "--starts", "0"])


def test_the_weightings_name_alans_two_terms_only():
    assert WEIGHTINGS["current"].change == 1.0 and WEIGHTINGS["current"].change_disagreement == 10.0
    assert WEIGHTINGS["balanced"].normalize and WEIGHTINGS["disagreement_only"].change == 0.0
