"""The results file summarised: per (preset, object, method), the mean successes over seeds with a
bootstrap 90 % interval, and issue 14's pre-registered bar judged on it (docs/science.md, "The plan").

Reads ``docs/results/exploration.csv`` (one row per finished run, written by ``alan reproduce --results``
from the store); nothing here is typed in by hand. ``alan results`` prints it.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from core.goals.results import METHOD_ORDER, TARGET_ORDER
from core.reproduce.report import RESULT_COLUMNS, RunResult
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


def _rank(name: str, order: Sequence[str]) -> int:
    return order.index(name) if name in order else len(order)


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


def format_summary(cells: Sequence[Cell], verdicts: Sequence[Verdict] = ()) -> str:
    """A Markdown table (mean and bootstrap 90 % interval over seeds, per-seed counts) and the bar."""
    lines = ["| preset | object | method | seeds | successes per seed | mean [90 % interval] | mean wall (min) |",
             "|---|---|---|---|---|---|---|"]
    for cell in cells:
        per_seed = ", ".join(f"s{seed}: {count}/{explored}" for seed, count, explored
                             in zip(cell.seeds, cell.successes, cell.explored, strict=True))
        wall = sum(cell.wall_s) / len(cell.wall_s) / 60
        lines.append(f"| {cell.preset} | {cell.kitchen}/{cell.target} | {cell.method} | {len(cell.seeds)} | "
                     f"{per_seed} | {cell.interval.format(2)} | {wall:.1f} |")
    if verdicts:
        lines += ["", "Bar (issue 14, pre-registered): ALAN's mean above LEXA's and random's on each object, "
                  "and ALAN lifting the knife.", ""]
        lines += [f"- {verdict.target}: {verdict.reason}" for verdict in verdicts]
    return "\n".join(lines) + "\n"
