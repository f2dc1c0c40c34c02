"""The reproduction's report from plain records: curves over seeds, the figure, the CSVs and the goal table."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from core.reproduce import (
    ExplorationRecord,
    GoalTrialRecord,
    Manifest,
    ReproduceConfig,
    exploration_curves,
    write_report,
)


def _run(method: str, seed: int, successes: list[bool], random_phase: int = 2) -> list[ExplorationRecord]:
    run_id = 10 * seed + len(method)
    rows = [ExplorationRecord("knife", method, seed, run_id, index, "random", True) for index in range(random_phase)]
    return rows + [ExplorationRecord("knife", method, seed, run_id, random_phase + index, "explore", success)
                   for index, success in enumerate(successes)]


def test_curves_count_explored_successes_only_with_mean_and_band_over_seeds():
    records = _run("alan", 0, [True, False, True]) + _run("alan", 1, [False, False, True, True])
    records += _run("lexa", 0, [False, False, False])
    curves = {curve.method: curve for curve in exploration_curves(records)}

    assert list(curves) == ["lexa", "alan"], "the paper's method order"
    alan = curves["alan"]
    assert alan.seeds == 2 and alan.target == "knife"
    # Seeds cut to the shortest (3 explored); the random phase's successes are not counted.
    np.testing.assert_allclose(alan.mean, [0.5, 0.5, 1.5])
    np.testing.assert_allclose(alan.low, [0, 0, 1])
    np.testing.assert_allclose(alan.high, [1, 1, 2])
    np.testing.assert_allclose(curves["lexa"].mean, [0, 0, 0])


def test_write_report_writes_the_figure_the_tables_and_the_raw_data(tmp_path):
    records = _run("alan", 0, [True, True]) + _run("ec", 0, [False, True])
    trials = [GoalTrialRecord("knife", "alan", 0, 3, 1, trial, trial < 6, None, 0.1) for trial in range(10)]
    trials += [GoalTrialRecord("knife", "ec", 0, 2, 1, trial, False, trial == 0, 0.2) for trial in range(10)]
    paths = write_report(tmp_path, records, trials, title="test")

    assert paths["figure"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(paths["trajectories"]) as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 8
    alan_rows = [row for row in rows if row["method"] == "alan"]
    assert [row["cumulative_successes"] for row in alan_rows] == ["0", "0", "1", "2"]
    assert [row["explored"] for row in alan_rows] == ["0", "0", "1", "2"]
    with open(paths["curves"]) as handle:
        curve_rows = list(csv.DictReader(handle))
    assert [(row["method"], row["explored"], float(row["mean"])) for row in curve_rows] == [
        ("ec", "1", 0.0), ("ec", "2", 1.0), ("alan", "1", 1.0), ("alan", "2", 2.0)]

    table = paths["table_md"].read_text().splitlines()
    assert table[0] == "| | Knife |"
    # A human label overrides the oracle (EC's first trial).
    assert table[2:] == ["| EC | 0.10 |", "| ALAN | 0.60 |"]
    with open(paths["table_csv"]) as handle:
        cells = {row["method"]: row for row in csv.DictReader(handle)}
    assert cells["alan"]["successes"] == "6" and cells["alan"]["trials"] == "10" and float(cells["alan"]["rate"]) == 0.6
    with open(paths["trials"]) as handle:
        assert len(list(csv.DictReader(handle))) == 20


def test_manifest_round_trip_and_refuses_another_reproduction(tmp_path):
    from core.reproduce.plan import RunEntry

    config = ReproduceConfig(preset="smoke", targets=("cabinet",), methods=("alan",), seeds=1)
    manifest = Manifest.open(tmp_path, config)
    manifest.runs["cabinet/alan/seed0"] = RunEntry(run_id=4, explored=True)
    manifest.goals["cabinet"] = 2
    manifest.save()

    again = Manifest.open(tmp_path, config)
    assert again.runs == {"cabinet/alan/seed0": RunEntry(run_id=4, explored=True, reached=False)}
    assert again.goals == {"cabinet": 2}
    with pytest.raises(ValueError, match="use another --out"):
        Manifest.open(tmp_path, ReproduceConfig(preset="small", targets=("cabinet",), methods=("alan",), seeds=1))


def test_config_orders_runs_and_rejects_unknown_names():
    config = ReproduceConfig(targets=("cabinet", "pot"), methods=("alan", "ec"), seeds=2)
    assert [key.name for key in config.keys()][:3] == ["cabinet/alan/seed0", "cabinet/ec/seed0", "cabinet/alan/seed1"]
    assert config.keys()[-1].kitchen == "kitchen2"
    with pytest.raises(KeyError):
        ReproduceConfig(targets=("sink",))
    with pytest.raises(AssertionError):
        ReproduceConfig(methods=("plan2explore",))


def test_results_rows_merge_by_run_identity_and_keep_the_others(tmp_path):
    from core.reproduce import RunResult, merge_results
    from core.reproduce.report import RESULT_COLUMNS

    path = tmp_path / "results" / "exploration.csv"
    merge_results(path, [RunResult("kitchen1", "knife", "random", 0, "paper", 125, 1, 401.6),
                         RunResult("kitchen1", "cabinet", "alan", 1, "paper", 60, 2, 300.0)])
    merge_results(path, [RunResult("kitchen1", "cabinet", "alan", 1, "paper", 125, 5, 700.4)])
    with open(path) as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == RESULT_COLUMNS
    assert rows[1:] == [["kitchen1", "cabinet", "alan", "1", "paper", "125", "5", "700"],
                        ["kitchen1", "knife", "random", "0", "paper", "125", "1", "402"]]


def _labelled(records: list[ExplorationRecord], labels: dict[int, bool]) -> list[ExplorationRecord]:
    """The records with operators' verdicts on the given stored indices."""
    import dataclasses

    return [dataclasses.replace(record, human_success=labels.get(record.index)) for record in records]


def test_human_curves_count_labelled_explored_trajectories_only():
    # Explored indices 2..5; seed 0 labelled at 2, 3, 5 (4 unlabelled), seed 1 at 2, 3; a random-phase label is ignored.
    records = _labelled(_run("alan", 0, [True, True, False, True]), {0: False, 2: True, 3: False, 5: True})
    records += _labelled(_run("alan", 1, [False, False, True, True]), {2: True, 3: True})
    records += _run("lexa", 0, [True, True, True, True])  # no labels: no human curve
    (human,) = exploration_curves(records, "human")
    assert (human.method, human.seeds) == ("alan", 2)
    # Seed 0's labelled verdicts True, False (, True); seed 1's True, True: cut to the 2 both have.
    np.testing.assert_allclose(human.mean, [1.0, 1.5])
    (oracle,) = exploration_curves(records, "oracle_on_labelled")
    np.testing.assert_allclose(oracle.mean, [0.5, 1.0])  # the oracle on indices 2, 3: seed 0 (1, 2), seed 1 (0, 0)


def test_the_report_adds_the_human_figure_and_the_agreement_per_object(tmp_path):
    records = _labelled(_run("alan", 0, [True, False, True, False]), {2: True, 3: True, 4: True, 5: False})
    records += [ExplorationRecord("cabinet", "ec", 0, 9, index, "explore", index % 2 == 0, index < 2)
                for index in range(4)]
    trials = [GoalTrialRecord("knife", "alan", 0, 3, 1, trial, trial < 5, None if trial > 3 else trial < 2, 0.1)
              for trial in range(10)]
    paths = write_report(tmp_path, records, trials, title="test")

    assert paths["human_figure"].name == "exploration_human.png"
    assert paths["human_figure"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(paths["human_curves"]) as handle:
        knife = [float(row["mean"]) for row in csv.DictReader(handle) if row["target"] == "knife"]
    assert knife == [1.0, 2.0, 3.0, 3.0]
    with open(paths["agreement_csv"]) as handle:
        rows = {(row["kind"], row["target"]): row for row in csv.DictReader(handle)}
    assert list(rows) == [("exploration", "cabinet"), ("exploration", "knife"), ("exploration", "all"),
                          ("goal", "knife"), ("goal", "all")]
    # Knife: human T T T F against the oracle T F T F: 3 of 4 agree; p_e = (3*2 + 1*2) / 16 = 0.5, kappa 0.5.
    knife_row = rows[("exploration", "knife")]
    assert (knife_row["labelled"], knife_row["agree"], knife_row["agreement"], knife_row["kappa"]) == (
        "4", "3", "0.750", "0.500")
    # Cabinet: human T T F F against the oracle T F T F: 2 of 4, kappa 0.
    assert (rows[("exploration", "cabinet")]["agree"], rows[("exploration", "cabinet")]["kappa"]) == ("2", "0.000")
    assert rows[("exploration", "all")]["labelled"] == "8" and rows[("exploration", "all")]["agree"] == "5"
    # Goal trials 0-3 labelled T T F F, the oracle said T for all four: 2 agree; the oracle has one class, kappa 0.
    assert (rows[("goal", "knife")]["labelled"], rows[("goal", "knife")]["agree"]) == ("4", "2")
    assert rows[("goal", "knife")]["kappa"] == "0.000"
    text = paths["agreement_md"].read_text()
    assert "Oracle-human agreement (exploration): 5 of 8 labelled agree (0.625)" in text
    with open(paths["trajectories"]) as handle:
        assert [row["human_success"] for row in csv.DictReader(handle) if row["method"] == "ec"] == ["1", "1", "0", "0"]


def test_without_labels_there_is_no_human_figure_and_the_agreement_says_so(tmp_path):
    paths = write_report(tmp_path, _run("alan", 0, [True]), [])
    assert "human_figure" not in paths and not (tmp_path / "exploration_human.png").exists()
    assert paths["agreement_md"].read_text().startswith("Oracle-human agreement: no trajectory")
    assert paths["agreement_csv"].read_text().strip() == ",".join(
        ["target", "kind", "labelled", "agree", "agreement", "kappa", "human_success", "oracle_success"])


def test_agreement_matches_known_kappas():
    from core.reproduce.stats import agreement

    assert agreement([]).rate is None and agreement([]).kappa is None
    perfect = agreement([(True, True), (False, False)])
    assert (perfect.rate, perfect.kappa) == (1.0, 1.0)
    assert agreement([(True, True), (True, True)]).kappa is None, "one class for both raters: undefined"
    # 20 items: 8 both yes, 2 human only, 4 oracle only, 6 both no -> p_o 0.7, p_e 0.5*0.6 + 0.5*0.4 = 0.5, kappa 0.4
    pairs = [(True, True)] * 8 + [(True, False)] * 2 + [(False, True)] * 4 + [(False, False)] * 6
    assert agreement(pairs).kappa == pytest.approx(0.4)
