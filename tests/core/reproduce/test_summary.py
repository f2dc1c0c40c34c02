"""The results file summarised over seeds, and issue 14's bar judged only on complete evidence."""

import json
import subprocess
import sys

import pytest

from core.reproduce import RunResult, merge_results
from core.reproduce.summary import format_summary, judge_bar, read_results, summarize


def _row(target, method, seed, successes, kitchen=None):
    kitchen = kitchen or ("kitchen2" if target == "fridge" else "kitchen1")
    return RunResult(kitchen, target, method, seed, "paper", 125, successes, 600.0)


def _grid(alan, lexa, random, targets=("cabinet", "knife", "fridge")):
    return [_row(target, method, seed, counts[seed]) for target in targets
            for method, counts in (("alan", alan), ("lexa", lexa), ("random", random)) for seed in range(3)]


def test_summary_reads_what_merge_results_wrote_and_orders_the_cells(tmp_path):
    path = tmp_path / "exploration.csv"
    merge_results(path, [_row("knife", "random", 1, 2), _row("knife", "random", 0, 0), _row("cabinet", "alan", 0, 4)])
    cells = summarize(read_results(path))
    assert [(cell.target, cell.method, cell.seeds, cell.successes) for cell in cells] == [
        ("cabinet", "alan", (0,), (4,)), ("knife", "random", (0, 1), (0, 2))]
    assert cells[1].interval.mean == 1.0 and cells[1].interval.low == 0.0 and cells[1].interval.high == 2.0
    table = format_summary(cells)
    assert "| paper | kitchen1/knife | random | 2 | s0: 0/125, s1: 2/125 | 1.00 [0.00, 2.00] | 10.0 |" in table


def test_the_bar_waits_for_every_seed_of_every_needed_method():
    rows = [row for row in _grid([5, 5, 5], [1, 1, 1], [0, 0, 0]) if not (row.target == "knife" and row.seed == 2
                                                                         and row.method == "lexa")]
    verdicts = {verdict.target: verdict for verdict in judge_bar(summarize(rows))}
    assert verdicts["cabinet"].met is True and verdicts["fridge"].met is True
    assert verdicts["knife"].met is None and "lexa seed 2" in verdicts["knife"].reason


def test_the_bar_fails_on_a_tie_and_on_a_knife_never_lifted():
    verdicts = {verdict.target: verdict for verdict in judge_bar(summarize(_grid([2, 1, 0], [1, 1, 1], [0, 0, 0])))}
    assert verdicts["cabinet"].met is False and "ALAN 1.00 ≤ LEXA 1.00" in verdicts["cabinet"].reason
    zero = {verdict.target: verdict for verdict in judge_bar(summarize(_grid([0, 0, 0], [0, 0, 0], [0, 0, 0])))}
    assert zero["knife"].met is False and "never lifted" in zero["knife"].reason
    assert "LEXA" in zero["cabinet"].reason and "RANDOM" in zero["cabinet"].reason


def test_other_presets_and_extra_seeds_do_not_enter_the_bar():
    rows = _grid([3, 3, 3], [1, 1, 1], [1, 1, 1])
    rows += [RunResult("kitchen1", "cabinet", "lexa", 0, "small", 30, 99, 60.0), _row("cabinet", "lexa", 7, 99)]
    verdicts = {verdict.target: verdict for verdict in judge_bar(summarize(rows))}
    assert verdicts["cabinet"].met is True, verdicts["cabinet"].reason


def test_alan_results_cli_prints_the_table_and_json(tmp_path):
    path = tmp_path / "exploration.csv"
    merge_results(path, _grid([3, 2, 4], [1, 0, 2], [0, 1, 0]))
    out = tmp_path / "summary.md"
    command = [sys.executable, "-m", "server.cli", "results", str(path), "--out", str(out), "--json"]
    result = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert [verdict["met"] for verdict in result["bar"]] == [True, True, True]
    alan = next(cell for cell in result["cells"] if cell["target"] == "cabinet" and cell["method"] == "alan")
    assert alan["successes"] == [3, 2, 4] and alan["mean"] == pytest.approx(3.0) and alan["low"] <= 3 <= alan["high"]
    assert "- cabinet: met: ALAN 3.00, LEXA 1.00, RANDOM 0.33" in out.read_text()

    broken = tmp_path / "broken.csv"
    broken.write_text("a,b\n1,2\n")
    failed = subprocess.run([sys.executable, "-m", "server.cli", "results", str(broken)], capture_output=True, text=True)
    assert failed.returncode != 0 and "is not a results file" in failed.stderr
