"""benchmarks/replay_decision.py: docs/science.md §33's rule, applied to the development runs."""

import csv

import pytest

from benchmarks.replay_decision import (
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
    """Both arms, three targets, both seeds; recent succeeds once more per seed unless ``changes`` say otherwise
    (``changes["fridge_recent_10"] = {...}``)."""
    return grid("recent", TARGETS, SEEDS, EXPLORED, **changes)


def test_the_arms_come_from_the_saved_schedule_and_planner():
    config = ExploreConfig().to_dict()
    assert arm_of(config) == "current"
    del config["schedule"]["recent_fraction"], config["schedule"]["recent_trajectories"]
    assert arm_of(config) == "current", "a store older than the option replayed uniformly"
    config["schedule"].update(recent_fraction=0.25, recent_trajectories=10)
    assert arm_of(config) == "recent"
    assert arm_of({**config, "schedule": {**config["schedule"], "recent_trajectories": 20}}) is None
    assert arm_of({**config, "schedule": {**config["schedule"], "recent_fraction": 0.5}}) is None
    config["planner"]["initial_mean"] = "previous"
    assert arm_of(config) is None, "§31's warm start is neither arm"


def test_recent_is_adopted_only_when_every_criterion_holds_on_complete_runs():
    decision = decide(_grid())
    assert decision.verdict == "adopt" and decision.reasons == []
    assert decision.totals[("knife", "recent")]["successes"] == 4
    assert all(met for *_, met in decision.criteria)


def test_a_needs_the_margin_on_the_fridge_or_the_knife_not_both():
    # The fridge short of the margin, the knife meeting it: (a) holds.
    fridge_short = _grid(fridge_recent_11={"successes": 1})
    decision = decide(fridge_short)
    assert decision.verdict == "adopt"
    assert [met for criterion, target, *_, met in decision.criteria if criterion.startswith("a, one part")] == [
        False, True]
    # Both short: (a) fails for good once their runs have finished.
    both_short = decide(_grid(fridge_recent_11={"successes": 1}, knife_recent_11={"successes": 1}))
    assert both_short.verdict == "keep"
    assert both_short.reasons[0].startswith("a: on the fridge or the knife") and "current 4, recent 6" in \
        both_short.reasons[0]
    # The margin summed on the knife but one of its seeds lost: that part fails, the fridge's holds.
    lost = _grid(knife_recent_10={"successes": 0}, knife_recent_11={"successes": 6}, fridge_recent_11={"successes": 1})
    assert decide(lost).verdict == "keep"


def test_a_waits_while_either_part_can_still_be_met_and_b_keeps_at_once():
    unfinished = {"status": "running", "explored": 40}
    # The knife's part failed for good (seed 10 lost and its pair finished); the fridge's runs still going.
    rows = _grid(knife_recent_10={"successes": 0}, fridge_recent_11=unfinished, fridge_current_11=unfinished)
    assert decide(rows).verdict == "incomplete"
    # Both parts failed for good: the fridge's seed 10 lost too.
    rows = _grid(knife_recent_10={"successes": 0}, fridge_recent_10={"successes": 0},
                 fridge_recent_11=unfinished, fridge_current_11=unfinished)
    decision = decide(rows)
    assert decision.verdict == "keep" and any(reason.startswith("not needed for the verdict: fridge/")
                                              for reason in decision.reasons)
    # (b): fewer on the cabinet, its four runs finished, the rest unfinished: keep at once.
    rows = _grid(cabinet_recent_10={"successes": 0}, cabinet_recent_11={"successes": 0},
                 fridge_recent_11=unfinished, knife_current_10=unfinished)
    decision = decide(rows)
    assert decision.verdict == "keep" and decision.reasons[0] == "b: successes not fewer on the cabinet: current 2, " \
        "recent 0"


def test_a_stores_runs_are_read_with_their_arm_bias_and_the_command_keeps_finished_ones(explored, tmp_path, capsys):
    engine, _, _, _, data_dir = explored
    (row,) = store_rows(engine)
    assert (row["target"], row["arm"], row["method"]) == ("cabinet", "current", "alan")
    assert set(RUN_COLUMNS) <= set(row) and float(row["translation_mean"]) > 0
    runs, out = tmp_path / "runs.csv", tmp_path / "decision.csv"
    assert main(["--db", str(data_dir / "alan.db"), "--runs", str(runs), "--out", str(out)]) == 0
    assert "not finished, not merged: cabinet/current/seed 0" in capsys.readouterr().err
    with open(out, newline="") as handle:
        written = list(csv.DictReader(handle))
    assert tuple(written[0]) == COLUMNS and written[-1]["criterion"] == "incomplete"
    with pytest.raises(SystemExit):
        main([])
