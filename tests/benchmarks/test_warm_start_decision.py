"""benchmarks/warm_start_decision.py: docs/science.md §31's rule, applied to the development runs."""

import csv

import pytest

from benchmarks.warm_start_decision import (
    COLUMNS,
    EXPLORED,
    RUN_COLUMNS,
    SEEDS,
    TARGETS,
    arm_of,
    decide,
    main,
    store_rows,
)
from core.explore import ExploreConfig
from tests.benchmarks.decision_rows import grid


def _grid(**changes):
    """Both arms, three targets, both seeds; previous succeeds once more per seed unless ``changes`` say otherwise
    (``changes["fridge_previous_10"] = {...}``)."""
    return grid("previous", TARGETS, SEEDS, EXPLORED, **changes)


def test_the_arms_come_from_the_saved_planner():
    config = ExploreConfig().to_dict()
    assert arm_of(config) == "current"
    del config["planner"]["initial_mean"]
    assert arm_of(config) == "current", "a store older than the option restarted from the policy"
    config["planner"]["initial_mean"] = "previous"
    assert arm_of(config) == "previous"
    config["planner"]["weights"] = {**config["planner"]["weights"], "normalize": True, "change_disagreement": 1}
    assert arm_of(config) is None, "§24's balanced objective is neither arm"


def test_previous_is_adopted_only_when_every_criterion_holds_on_complete_runs():
    decision = decide(_grid())
    assert decision.verdict == "adopt" and decision.reasons == []
    assert decision.totals[("fridge", "previous")]["successes"] == 4
    assert all(met for *_, met in decision.criteria)


def test_the_fridge_needs_a_margin_summed_and_no_loss_on_either_seed():
    # One more success in all: short of the margin.
    short = decide(_grid(fridge_previous_11={"successes": 1}))
    assert short.verdict == "keep" and "at least 2 more successes on the fridge: current 2, previous 3" in short.reasons[0]
    # The margin summed, but a seed lost.
    lost = decide(_grid(fridge_previous_10={"successes": 0}, fridge_previous_11={"successes": 5},
                        fridge_current_10={"successes": 1}))
    assert lost.verdict == "keep" and any("seed 10" in reason for reason in lost.reasons)


def test_a_failed_object_whose_runs_have_finished_keeps_at_once_and_anything_else_waits():
    rows = [row for row in _grid(knife_previous_10={"successes": 0}, knife_previous_11={"successes": 0})
            if row["target"] != "cabinet"]
    decision = decide(rows)
    assert decision.verdict == "keep"
    assert decision.reasons[0] == "b: successes not fewer on the knife: current 2, previous 0"
    assert any(reason.startswith("not needed for the verdict: cabinet/") for reason in decision.reasons)
    # The same counts with a knife run unfinished: nothing is decided yet.
    rows = [row if (row["target"], row["arm"], row["seed"]) != ("knife", "previous", 11)
            else {**row, "status": "running", "explored": 60} for row in rows]
    assert decide(rows).verdict == "incomplete"
    # A method other than alan never counts.
    wrong = [{**row, "method": "ec"} if row["target"] == "fridge" and row["arm"] == "previous" else row
             for row in _grid()]
    assert decide(wrong).verdict == "incomplete"


def test_a_stores_runs_are_read_with_their_arm_and_the_command_keeps_finished_ones(explored, tmp_path, capsys):
    engine, _, _, _, data_dir = explored
    (row,) = store_rows(engine)
    assert (row["target"], row["arm"], row["method"]) == ("cabinet", "current", "alan")
    assert set(RUN_COLUMNS) <= set(row) and float(row["translation_mean"]) > 0
    runs, out = tmp_path / "runs.csv", tmp_path / "decision.csv"
    assert main(["--db", str(data_dir / "alan.db"), "--runs", str(runs), "--out", str(out)]) == 0
    assert "not finished, not merged: cabinet/current/seed 0" in capsys.readouterr().err
    with open(runs, newline="") as handle:
        assert list(csv.DictReader(handle)) == [], "an unfinished run is not kept"
    with open(out, newline="") as handle:
        written = list(csv.DictReader(handle))
    assert tuple(written[0]) == COLUMNS and written[-1]["criterion"] == "incomplete"
    with pytest.raises(SystemExit):
        main([])


def test_a_seed_lost_on_the_fridge_keeps_once_that_seeds_two_runs_have_finished():
    """(a)'s "no fewer on either seed" reads one seed's pair, so the other seed's runs cannot change it."""
    lost_10 = {"fridge_previous_10": {"successes": 8}, "fridge_current_10": {"successes": 9}}
    unfinished_11 = {"status": "running", "explored": 30}
    rows = _grid(**lost_10, fridge_previous_11=unfinished_11, fridge_current_11=unfinished_11)
    decision = decide(rows)
    assert decision.verdict == "keep"
    assert decision.reasons[0] == "a: no fewer successes on seed 10 on the fridge: current 9, previous 8"
    assert any(reason.startswith("not needed for the verdict: fridge/") for reason in decision.reasons)
    # Seed 10 held and seed 11 unfinished: the sums and seed 11 are still to come.
    assert decide(_grid(fridge_previous_11=unfinished_11, fridge_current_11=unfinished_11)).verdict == "incomplete"
    # Seed 10 lost but one of its two runs unfinished: not decided yet.
    rows = _grid(fridge_previous_10={"successes": 8, **unfinished_11}, fridge_current_10={"successes": 9})
    assert decide(rows).verdict == "incomplete"
