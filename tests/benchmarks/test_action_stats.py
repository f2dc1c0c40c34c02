"""benchmarks/action_stats.py: the size and consistency of a stored run's executed actions."""

import csv

import numpy as np
import pytest

from benchmarks.action_stats import COLUMNS, action_figures, action_rows, main


def test_the_figures_tell_committed_commands_from_noise():
    steady = np.zeros((2, 20, 7))
    steady[:, :, 1] = np.linspace(-1.0, 1.0, 20)  # a pull that grows step by step
    steady[:, :, 6] = 1.0  # gripper held shut
    figures = action_figures(steady)
    assert figures["lag1"] > 0.8 and figures["gripper_flips"] == 0.0
    assert figures["translation_mean"] == pytest.approx(np.abs(np.linspace(-1, 1, 20)).mean() / 3)
    assert figures["saturated"] == pytest.approx((np.abs(np.linspace(-1, 1, 20)) > 0.7).mean() / 3)
    alternating = np.zeros((1, 20, 7))
    alternating[0, :, :6] = np.where(np.arange(20) % 2, 1.0, -1.0)[:, None]
    alternating[0, :, 6] = np.where(np.arange(20) % 2, 1.0, -1.0)
    figures = action_figures(alternating)
    assert figures["lag1"] < -0.9 and figures["gripper_flips"] == 1.0 and figures["saturated"] == 1.0
    noise = np.random.default_rng(0).uniform(-1, 1, size=(400, 20, 7))
    figures = action_figures(noise)
    assert abs(figures["lag1"]) < 0.1 and figures["translation_mean"] == pytest.approx(0.5, abs=0.02)
    assert figures["gripper_flips"] == pytest.approx(0.5, abs=0.03)
    # A trajectory that never moves the arm has no autocorrelation; it is left out, not counted as 0.
    assert np.isnan(action_figures(np.zeros((1, 5, 7)))["lag1"])
    with pytest.raises(ValueError, match="actions must be"):
        action_figures(np.zeros((3, 7)))


def test_a_stored_runs_rows_are_its_explored_actions_figures(explored, tmp_path):
    engine, store, run_id, _, data_dir = explored
    trajectories = [store.load(run_id, index) for index in range(store.count(run_id))]
    actions = np.stack([t.actions for t in trajectories if t.phase == "explore"])
    (row,) = action_rows(engine, finished_only=False)
    assert row["explored"] == len(actions)
    for name, value in action_figures(actions).items():
        assert row[name] == pytest.approx(value, nan_ok=True)
    blocks = action_rows(engine, finished_only=False, block=2)
    assert sum(block["explored"] for block in blocks) == row["explored"]
    out = tmp_path / "actions.csv"
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(out), "--all"]) == 0
    (written,) = list(csv.DictReader(open(out)))
    assert tuple(written) == COLUMNS and float(written["translation_mean"]) == pytest.approx(row["translation_mean"],
                                                                                             abs=1e-3)
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(tmp_path / "finished.csv")]) == 0
    assert list(csv.DictReader(open(tmp_path / "finished.csv"))) == [], "an unfinished run is left out by default"
    with pytest.raises(SystemExit, match="--block"):
        main(["--db", str(data_dir / "alan.db"), "--block", "0"])
    with pytest.raises(SystemExit, match="no database"):
        main(["--db", str(tmp_path / "missing.db")])
