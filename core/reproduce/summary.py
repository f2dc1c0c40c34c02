"""The results files summarised: per (preset, object, method), the mean successes over seeds with a
bootstrap 90 % interval, and issue 14's pre-registered bar judged on it (docs/science.md, "The plan");
and the goal-reaching success rate per seed with its mean and interval over seeds (Table I's cells).

Reads ``docs/results/exploration.csv`` (one row per finished run, written by ``alan reproduce --results``
from the store) and ``docs/results/goals.csv`` (one row per run's goal trials, ``--goal-results``);
nothing here is typed in by hand. ``alan results [--goals]`` prints them.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from core.goals.results import METHOD_ORDER, TARGET_ORDER
from core.reproduce.report import GOAL_COLUMNS, RESULT_COLUMNS, GoalResult, RunResult, _rank
from core.reproduce.stats import Interval, bootstrap_interval

BAR_TARGETS = ("cabinet", "knife", "fridge")
BAR_SEEDS = (0, 1, 2)
BAR_BASELINES = ("lexa", "random")


def read_results(path: Path) -> list[RunResult]:
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames or ()) == RESULT_COLUMNS, (path, reader.fieldnames)
        return [RunResult(row["kitchen"], row["target"], row["method"], int(row["seed"]), row["preset"],
                          int(row["explored"]), int(row["successes"]), float(row["wall_s"])) for row in reader]


@dataclass(frozen=True)
class Cell:
    """One (preset, object, method): its runs' successes by seed and their mean with its interval."""

    preset: str
    kitchen: str
    target: str
    method: str
    seeds: tuple[int, ...]
    successes: tuple[int, ...]
    explored: tuple[int, ...]
    wall_s: tuple[float, ...]
    interval: Interval = field(compare=False)


def summarize(results: Sequence[RunResult]) -> list[Cell]:
    groups: dict[tuple[str, str, str, str], list[RunResult]] = {}
    for result in results:
        groups.setdefault((result.preset, result.kitchen, result.target, result.method), []).append(result)
    cells = []
    for (preset, kitchen, target, method), runs in groups.items():
        runs = sorted(runs, key=lambda run: run.seed)
        cells.append(Cell(preset, kitchen, target, method, tuple(run.seed for run in runs),
                          tuple(run.successes for run in runs), tuple(run.explored for run in runs),
                          tuple(run.wall_s for run in runs), bootstrap_interval([run.successes for run in runs])))
    return sorted(cells, key=lambda cell: (cell.preset, _rank(cell.target, TARGET_ORDER),
                                           _rank(cell.method, METHOD_ORDER)))


@dataclass(frozen=True)
class Verdict:
    """The bar on one object: ``met`` is None while a needed run is missing."""

    target: str
    met: bool | None
    reason: str


def judge_bar(cells: Sequence[Cell], preset: str = "paper", targets: Sequence[str] = BAR_TARGETS,
              seeds: Sequence[int] = BAR_SEEDS) -> list[Verdict]:
    """Issue 14's bar: on each object ALAN's mean above LEXA's and above random's (and on the knife above
    zero), judged only when every needed method has every evaluation seed."""
    by_key = {(cell.target, cell.method): cell for cell in cells if cell.preset == preset}
    verdicts = []
    for target in targets:
        needed = ("alan", *BAR_BASELINES)
        missing = [f"{method} seed {seed}" for method in needed for seed in seeds
                   if (target, method) not in by_key or seed not in by_key[(target, method)].seeds]
        if missing:
            verdicts.append(Verdict(target, None, "not judged: missing " + ", ".join(missing)))
            continue
        mean = {method: _mean_over(by_key[(target, method)], seeds) for method in needed}
        failures = [f"ALAN {mean['alan']:.2f} ≤ {method.upper()} {mean[method]:.2f}"
                    for method in BAR_BASELINES if not mean["alan"] > mean[method]]
        if target == "knife" and not mean["alan"] > 0:
            failures.append("ALAN never lifted the knife")
        summary = ", ".join(f"{method.upper()} {mean[method]:.2f}" for method in needed)
        verdicts.append(Verdict(target, not failures, ("met: " + summary) if not failures
                                else "not met: " + "; ".join(failures)))
    return verdicts


def _mean_over(cell: Cell, seeds: Sequence[int]) -> float:
    values = [successes for seed, successes in zip(cell.seeds, cell.successes, strict=True) if seed in seeds]
    return sum(values) / len(values)


def format_summary(cells: Sequence[Cell], verdicts: Sequence[Verdict] = (), seeds: Sequence[int] = BAR_SEEDS) -> str:
    """A Markdown table (mean and bootstrap 90 % interval over seeds, per-seed counts) and the bar, judged on
    ``seeds``."""
    lines = ["| preset | object | method | seeds | successes per seed | mean [90 % interval] | mean wall (min) |",
             "|---|---|---|---|---|---|---|"]
    for cell in cells:
        per_seed = ", ".join(f"s{seed}: {count}/{explored}" for seed, count, explored
                             in zip(cell.seeds, cell.successes, cell.explored, strict=True))
        wall = sum(cell.wall_s) / len(cell.wall_s) / 60
        lines.append(f"| {cell.preset} | {cell.kitchen}/{cell.target} | {cell.method} | {len(cell.seeds)} | "
                     f"{per_seed} | {cell.interval.format(2)} | {wall:.1f} |")
    if verdicts:
        on = ", ".join(map(str, seeds))
        lines += ["", f"Bar (issue 14, pre-registered; judged on seeds {on}): ALAN's mean above LEXA's and "
                  "random's on each object, and ALAN lifting the knife.", ""]
        lines += [f"- {verdict.target}: {verdict.reason}" for verdict in verdicts]
    return "\n".join(lines) + "\n"


def read_goal_results(path: Path) -> list[GoalResult]:
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames or ()) == GOAL_COLUMNS, (path, reader.fieldnames)
        return [GoalResult(row["kitchen"], row["target"], row["method"], int(row["seed"]), row["preset"],
                           int(row["trials"]), int(row["successes"])) for row in reader]


@dataclass(frozen=True)
class GoalCell:
    """One (preset, object, method) of the goal table: each seed's trials, successes and success rate,
    and the mean rate over seeds with its bootstrap interval. A seed with no trial has no rate and is
    left out of the mean (``interval`` is None when no seed has a trial)."""

    preset: str
    kitchen: str
    target: str
    method: str
    seeds: tuple[int, ...]
    trials: tuple[int, ...]
    successes: tuple[int, ...]
    rates: tuple[float | None, ...]
    interval: Interval | None = field(compare=False)


def summarize_goals(results: Sequence[GoalResult]) -> list[GoalCell]:
    groups: dict[tuple[str, str, str, str], list[GoalResult]] = {}
    for result in results:
        groups.setdefault((result.preset, result.kitchen, result.target, result.method), []).append(result)
    cells = []
    for (preset, kitchen, target, method), runs in groups.items():
        runs = sorted(runs, key=lambda run: run.seed)
        rates = tuple(run.successes / run.trials if run.trials else None for run in runs)
        judged = [rate for rate in rates if rate is not None]
        cells.append(GoalCell(preset, kitchen, target, method, tuple(run.seed for run in runs),
                              tuple(run.trials for run in runs), tuple(run.successes for run in runs), rates,
                              bootstrap_interval(judged) if judged else None))
    return sorted(cells, key=lambda cell: (cell.preset, _rank(cell.target, TARGET_ORDER),
                                           _rank(cell.method, METHOD_ORDER)))


def format_goal_summary(cells: Sequence[GoalCell]) -> str:
    """A Markdown table: per (preset, object, method) each seed's successes / trials and the mean success
    rate over seeds with its bootstrap 90 % interval."""
    lines = ["| preset | object | method | seeds | successes per seed | mean rate [90 % interval] |",
             "|---|---|---|---|---|---|"]
    for cell in cells:
        per_seed = ", ".join(f"s{seed}: {count}/{trials}" for seed, count, trials
                             in zip(cell.seeds, cell.successes, cell.trials, strict=True))
        mean = "no trials" if cell.interval is None else cell.interval.format(2)
        lines.append(f"| {cell.preset} | {cell.kitchen}/{cell.target} | {cell.method} | {len(cell.seeds)} | "
                     f"{per_seed} | {mean} |")
    return "\n".join(lines) + "\n"
