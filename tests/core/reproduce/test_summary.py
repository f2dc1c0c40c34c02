"""The results file summarised over seeds, and issue 14's bar judged only on complete evidence."""

import json
import subprocess
import sys

import pytest

from core.reproduce import GoalResult, RunResult, merge_goal_results, merge_results
from core.reproduce.stats import exact_bootstrap
from core.reproduce.summary import (
    format_goal_summary,
    format_summary,
    judge_bar,
    read_goal_results,
    read_results,
    summarize,
    summarize_goals,
)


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


def test_alan_results_judges_the_bar_on_the_seeds_it_is_given(tmp_path):
    # Seeds 0-2: ALAN above both on every object. Seeds 3-5 on the cabinet only: ALAN level with LEXA.
    path = tmp_path / "exploration.csv"
    new = [_row("cabinet", method, seed, count) for method, counts in (("alan", [2, 2, 2]), ("lexa", [2, 3, 1]),
                                                                        ("random", [0, 0, 0]))
           for seed, count in zip((3, 4, 5), counts, strict=True)]
    merge_results(path, _grid([3, 2, 4], [1, 0, 2], [0, 1, 0]) + new)
    command = [sys.executable, "-m", "server.cli", "results", str(path)]
    default = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    assert "judged on seeds 0, 1, 2" in default and "- cabinet: met: ALAN 3.00, LEXA 1.00, RANDOM 0.33" in default
    assert "| paper | kitchen1/cabinet | alan | 6 |" in default, "the table shows every seed"
    replicated = subprocess.run([*command, "--bar-seeds", "3", "4", "5", "--json"], capture_output=True, text=True,
                                check=True).stdout
    bar = {verdict["target"]: verdict for verdict in json.loads(replicated)["bar"]}
    assert bar["cabinet"]["met"] is False and "ALAN 2.00 ≤ LEXA 2.00" in bar["cabinet"]["reason"]
    assert bar["knife"]["met"] is None and "alan seed 3" in bar["knife"]["reason"]


def _goal(target, method, seed, successes, trials=10, preset="paper"):
    kitchen = "kitchen2" if target in ("fridge", "shelf") else "kitchen1"
    return GoalResult(kitchen, target, method, seed, preset, trials, successes)


def test_goal_results_give_each_seeds_rate_and_the_mean_with_its_interval(tmp_path):
    path = tmp_path / "goals.csv"
    merge_goal_results(path, [_goal("knife", "alan", 1, 7), _goal("knife", "alan", 0, 3), _goal("knife", "alan", 2, 5),
                              _goal("cabinet", "random", 0, 0), _goal("cabinet", "random", 1, 0, trials=0),
                              _goal("cabinet", "lexa", 0, 2, preset="small")])
    cells = summarize_goals(read_goal_results(path))
    assert [(cell.preset, cell.target, cell.method) for cell in cells] == [
        ("paper", "cabinet", "random"), ("paper", "knife", "alan"), ("small", "cabinet", "lexa")]
    knife = cells[1]
    assert knife.seeds == (0, 1, 2) and knife.rates == (0.3, 0.7, 0.5)
    # The known case: the exact bootstrap of (0.3, 0.7, 0.5) over all 27 resamples, which 10 000 draws approach.
    exact = exact_bootstrap([0.3, 0.7, 0.5])
    assert knife.interval.mean == pytest.approx(0.5)
    assert knife.interval.low == pytest.approx(exact.low, abs=0.03) and knife.interval.high == pytest.approx(exact.high,
                                                                                                              abs=0.03)
    assert knife.interval.low < 0.5 < knife.interval.high
    random = cells[0]
    assert random.rates == (0.0, None) and random.interval.n == 1, "a seed without trials has no rate"
    table = format_goal_summary(cells)
    assert "| paper | kitchen1/knife | alan | 3 | s0: 3/10, s1: 7/10, s2: 5/10 | 0.50 [" in table
    assert "| paper | kitchen1/cabinet | random | 2 | s0: 0/10, s1: 0/0 | 0.00 (1 seed) |" in table


def test_alan_results_cli_summarises_the_goal_results(tmp_path):
    exploration, goals = tmp_path / "exploration.csv", tmp_path / "goals.csv"
    merge_goal_results(goals, [_goal("fridge", "alan", seed, count) for seed, count in enumerate([2, 4, 6])])
    out = tmp_path / "summary.md"
    command = [sys.executable, "-m", "server.cli", "results", "--goals", str(goals), "--json", "--out", str(out)]
    only_goals = json.loads(subprocess.run(command, capture_output=True, text=True, check=True, cwd=tmp_path).stdout)
    assert list(only_goals) == ["goals"], "no exploration.csv at the default path: the goals alone"
    (fridge,) = only_goals["goals"]
    assert fridge["rates"] == [0.2, 0.4, 0.6] and fridge["mean"] == pytest.approx(0.4)
    assert fridge["low"] < 0.4 < fridge["high"] and fridge["level"] == 0.9
    assert "| paper | kitchen2/fridge | alan | 3 | s0: 2/10, s1: 4/10, s2: 6/10 | 0.40 [" in out.read_text()

    merge_results(exploration, _grid([3, 2, 4], [1, 0, 2], [0, 1, 0]))
    both = subprocess.run([sys.executable, "-m", "server.cli", "results", str(exploration), "--goals", str(goals)],
                          capture_output=True, text=True, check=True).stdout
    assert "- cabinet: met" in both and "Goal reaching" in both and "kitchen2/fridge | alan" in both
    failed = subprocess.run([sys.executable, "-m", "server.cli", "results", "--goals", str(exploration)],
                            capture_output=True, text=True, cwd=tmp_path)
    assert failed.returncode != 0 and "is not a results file" in failed.stderr
