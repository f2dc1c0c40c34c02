"""benchmarks/weighting_decision.py: docs/science.md §24's rule, applied to the development runs' counts."""

import csv
import json

import pytest

from benchmarks.weighting_decision import (
    ARMS,
    COLUMNS,
    EXPLORED,
    RUN_COLUMNS,
    SEEDS,
    arm_of,
    decide,
    main,
    merge_runs,
    read_runs,
    store_rows,
)
from core.explore import ExploreConfig


def _row(target, arm, seed, successes=0, target_moved=60, other_only=10, status="finished", explored=EXPLORED):
    return {"target": target, "arm": arm, "seed": seed, "method": "alan", "status": status, "explored": explored,
            "successes": successes, "target_moved": target_moved, "other_only": other_only,
            "nothing": explored - target_moved - other_only, "run": 1, "name": ""}


def _grid(**changes):
    """Both arms, both targets, both seeds; ``changes[(target, arm, seed)]`` overrides that run's counts."""
    rows = []
    for target in ("cabinet", "knife"):
        for arm in ARMS:
            for seed in SEEDS:
                base = {"target_moved": 70, "other_only": 5, "successes": 3} if arm == "balanced" else {}
                rows.append(_row(target, arm, seed, **{**base, **changes.get(f"{target}_{arm}_{seed}", {})}))
    return rows


def test_the_arms_are_the_current_defaults_and_the_balanced_objective():
    assert arm_of(ExploreConfig().to_dict()["planner"]["weights"]) == "current"
    assert arm_of({**ARMS["current"], "normalize": True, "change_disagreement": 1}) == "balanced"
    assert arm_of({**ARMS["current"], "change_disagreement": 100.0}) is None


def test_balanced_is_adopted_only_when_every_criterion_holds_on_complete_runs():
    decision = decide(_grid())
    assert decision.verdict == "adopt" and decision.reasons == []
    assert decision.totals[("knife", "balanced")]["target_moved"] == 140
    assert decision.totals[("knife", "current")]["seeds"] == "10 11"
    assert len(decision.criteria) == 5 and all(met for *_, met in decision.criteria)


@pytest.mark.parametrize("changes, failing", [
    # (a) the cabinet's target moved as often under both arms: not more.
    ({"cabinet_balanced_10": {"target_moved": 60}, "cabinet_balanced_11": {"target_moved": 60}}, "a: more"),
    # (b) one success fewer on the knife, summed over the seeds.
    ({"knife_current_10": {"successes": 7}}, "b: successes not fewer"),
    # (c) the knife's other-only count is not lower.
    ({"knife_balanced_11": {"other_only": 15}}, "c: fewer move only another object"),
])
def test_one_failed_criterion_keeps_the_weights(changes, failing):
    decision = decide(_grid(**changes))
    assert decision.verdict == "keep"
    assert len(decision.reasons) == 1 and decision.reasons[0].startswith(failing)


def test_partial_runs_decide_nothing_whatever_their_sums_say():
    rows = _grid()
    rows[-1] = {**rows[-1], "status": "running", "explored": 80}
    decision = decide(rows)
    assert decision.verdict == "incomplete" and "80 of 125 explored" in decision.reasons[0]
    assert decide(_grid()[1:]).verdict == "incomplete", "a missing seed"


def test_a_criterion_failed_on_an_object_whose_runs_have_all_finished_keeps_the_weights_at_once():
    """The rule is a conjunction: the knife's four finished runs failing (b) decide it, the cabinet's runs to come
    cannot undo that (§30). A failure on an object with a run still going decides nothing."""
    rows = [row for row in _grid(knife_current_11={"successes": 9}) if (row["target"], row["seed"]) != ("cabinet", 11)]
    decision = decide(rows)
    assert decision.verdict == "keep"
    assert decision.reasons[0] == "b: successes not fewer on the knife: current 9, balanced 6"
    assert any("not needed for the verdict: cabinet/current: seeds [10]" in reason for reason in decision.reasons)
    running = _grid(cabinet_current_11={"successes": 9})
    running[0] = {**running[0], "status": "running", "explored": 80}  # cabinet/current/10 still going
    assert decide(running).verdict == "incomplete"
    assert decide(_grid(cabinet_current_11={"successes": 9})).verdict == "keep"


def test_a_store_is_read_into_its_arm_and_the_command_writes_the_csv(explored, tmp_path):
    engine, store, run_id, _, data_dir = explored
    (row,) = store_rows(engine)
    assert row["arm"] == "current" and row["target"] == "cabinet" and row["run"] == run_id
    out = tmp_path / "decision.csv"
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(out)]) == 0
    written = list(csv.DictReader(open(out)))
    assert tuple(written[0]) == COLUMNS
    assert written[-1]["row"] == "verdict" and written[-1]["criterion"] == "incomplete"
    assert {r["criterion"] for r in written if r["row"] == "criterion"} >= {"b: successes not fewer"}
    # A run whose weights are neither arm's is refused, naming it.
    with engine.begin() as connection:
        connection.exec_driver_sql("UPDATE runs SET config = ? WHERE id = ?",
                                   (json.dumps({"planner": {"weights": {**ARMS["current"], "change": 2.0}}}), run_id))
    with pytest.raises(SystemExit, match="neither arm's"):
        main(["--db", str(data_dir / "alan.db")])
    with pytest.raises(SystemExit, match="no database"):
        main(["--db", str(tmp_path / "absent.db")])


def test_the_committed_runs_file_gathers_runs_finished_in_different_sessions(tmp_path, capsys):
    runs = tmp_path / "runs.csv"
    grid = _grid()
    first, second = grid[:4], grid[4:]  # the cabinet's four runs in one session, the knife's in the next
    merged, unfinished = merge_runs(runs, first + [{**second[0], "status": "running", "explored": 30}])
    assert len(merged) == 4 and len(unfinished) == 1, "an unfinished run is not written"
    assert decide(read_runs(runs)).verdict == "incomplete"
    merge_runs(runs, second)
    rows = read_runs(runs)
    assert len(rows) == 8 and tuple(rows[0]) == RUN_COLUMNS
    assert decide(rows).verdict == "adopt"
    # A run finished again (a rerun) replaces its row rather than adding one.
    merge_runs(runs, [{**second[0], "successes": 9}])
    rows = read_runs(runs)
    assert len(rows) == 8 and sum(row["successes"] for row in rows if row["target"] == "knife") == 9 + 0 + 3 + 3
    out = tmp_path / "decision.csv"
    assert main(["--runs", str(runs), "--out", str(out)]) == 0
    assert list(csv.DictReader(open(out)))[-1]["criterion"] == "keep", "9 successes under current: (b) fails"
    assert "verdict: keep" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--out", str(out)])  # neither stores nor the runs file
