"""Table I from trial records: rates over judged trials, human labels over the oracle, paper order."""

from __future__ import annotations

from core.goals.results import TrialRecord, format_table, success_table, table_rows


def _records(method, target, outcomes, human=None):
    human = human or [None] * len(outcomes)
    return [TrialRecord(method, target, oracle, label) for oracle, label in zip(outcomes, human, strict=True)]


def test_rates_count_judged_trials_and_human_labels_win():
    records = (
        _records("alan", "cabinet", [True] * 10)
        + _records("alan", "knife", [True] * 6 + [False] * 4)
        + _records("ec", "cabinet", [True] * 7 + [False] * 3)
        + _records("ec", "knife", [None] * 10, human=[False] * 9 + [True])
        + _records("lexa", "knife", [None] * 10)
    )
    table = success_table(records)
    assert table["alan"]["cabinet"].rate == 1.0
    assert table["alan"]["knife"].rate == 0.6
    assert table["ec"]["cabinet"].rate == 0.7
    assert table["ec"]["knife"].rate == 0.1 and table["ec"]["knife"].judged == 10
    assert table["lexa"]["knife"].rate is None and table["lexa"]["knife"].trials == 10
    assert TrialRecord("awr", "cabinet", True, False).success is False


def test_the_table_has_the_papers_rows_and_columns():
    records = (_records("alan", "fridge", [True, False]) + _records("lexa", "cabinet", [False, False])
               + _records("ec", "shelf", [True]) + _records("alan", "cabinet", [True]))
    targets, rows = table_rows(success_table(records))
    assert targets == ["cabinet", "fridge", "shelf"]
    assert [method for method, _ in rows] == ["lexa", "ec", "alan"]
    text = format_table(success_table(records)).splitlines()
    assert text[0] == "| | Cabinet | Fridge | Top Shelf |"
    assert text[2] == "| LEXA | 0.00 | - | - |"
    assert text[3] == "| EC | - | - | 1.00 |"
    assert text[4] == "| ALAN | 1.00 | 0.50 | - |"

