"""benchmarks/planner_probe.py's --from-run: the planners compared on the networks a stored run trained."""

from __future__ import annotations

import pytest

from benchmarks.planner_probe import main, probe_run, summarise


def test_a_stored_runs_networks_drive_each_planner_variant_from_the_same_starts(explored_run, monkeypatch):
    data_dir, run_id, _ = explored_run
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    result = probe_run(data_dir / "runs" / str(run_id), starts=2, actors=["cem", "cem_previous", "random"],
                       data_dir=data_dir)
    assert (result["kitchen"], result["target"], result["method"]) == ("kitchen1", "cabinet", "alan")
    assert result["updates"] > 0
    outcomes = result["outcomes"]
    assert [row["actor"] for row in outcomes] == ["cem", "cem", "cem_previous", "cem_previous", "random", "random"]
    assert [row["start"] for row in outcomes[:2]] == [row["start"] for row in outcomes[2:4]], "the same start states"
    summary = summarise(result)
    for name in ("cem", "cem_previous", "random"):
        assert summary[name]["trajectories"] == 2
        assert 0.0 < summary[name]["translation_mean"] <= 1.0 and -1.0 <= summary[name]["lag1"] <= 1.0


def test_bad_arguments_are_refused_with_a_message(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--actors", "cem", "cem_sideways"])
    assert "unknown actors ['cem_sideways']" in capsys.readouterr().err
    (tmp_path / "runs" / "3").mkdir(parents=True)
    with pytest.raises(SystemExit, match="no checkpoint"):
        main(["--from-run", str(tmp_path / "runs" / "3"), "--actors", "cem"])
