"""``alan results``: the results file summarised over seeds (mean, bootstrap 90 % interval) and issue 14's
bar judged on it, and with ``--goals`` the goal results' success rate per seed, mean and interval
(``core.reproduce.summary``)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "results",
        help="summarise docs/results/exploration.csv over seeds and judge the exploration bar",
        description="Per (preset, object, method): the oracle successes of each finished run, their mean over "
        "seeds and a percentile-bootstrap 90 % interval (seeds resampled, 10 000 draws, fixed generator); "
        "then issue 14's bar (ALAN above LEXA and random on the cabinet, knife and fridge, seeds 0-2), "
        "judged only once every needed run has finished.",
    )
    parser.add_argument("csv", nargs="?", type=Path, default=None,
                        help="the results file (written by alan reproduce --results; default "
                        "docs/results/exploration.csv, which --goals may do without)")
    parser.add_argument("--goals", type=Path, default=None,
                        help="also summarise this goal results file (docs/results/goals.csv, written by alan "
                        "reproduce --goal-results): per (preset, object, method) the success rate of each seed, "
                        "their mean and a bootstrap 90 %% interval over seeds")
    parser.add_argument("--preset", default="paper", help="the preset the bar is judged at")
    parser.add_argument("--bar-seeds", type=int, nargs="+", default=None, metavar="SEED",
                        help="judge the bar on these seeds instead of the evaluation seeds 0 1 2 (a replication on "
                        "new seeds, docs/science.md §41); the table still shows every seed")
    parser.add_argument("--out", type=Path, default=None, help="also write the Markdown summary here")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of Markdown")
    parser.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from core.reproduce.summary import (
        BAR_SEEDS,
        format_goal_summary,
        format_summary,
        judge_bar,
        read_goal_results,
        read_results,
        summarize,
        summarize_goals,
    )

    path = args.csv or DEFAULT_CSV
    payload: dict[str, Any] = {}
    parts = []
    if args.csv is not None or args.goals is None or path.is_file():
        cells = _read(path, lambda: summarize(read_results(path)))
        seeds = tuple(args.bar_seeds) if args.bar_seeds else BAR_SEEDS
        verdicts = judge_bar(cells, preset=args.preset, seeds=seeds)
        parts.append(format_summary(cells, verdicts, seeds))
        payload["cells"] = [_interval_fields(cell) for cell in cells]
        payload["bar"] = [dataclasses.asdict(verdict) for verdict in verdicts]
    if args.goals is not None:
        goals = args.goals
        goal_cells = _read(goals, lambda: summarize_goals(read_goal_results(goals)))
        parts.append("Goal reaching (success rate per seed; mean and bootstrap 90 % interval over seeds):\n\n"
                     + format_goal_summary(goal_cells))
        payload["goals"] = [_interval_fields(cell) for cell in goal_cells]
    text = "\n".join(parts)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    if args.json:
        print(json.dumps(payload))
    else:
        print(text, end="")
    return 0


DEFAULT_CSV = Path("docs/results/exploration.csv")


def _read(path: Path, summarise: Callable[[], list[Any]]) -> list[Any]:
    if not path.is_file():
        raise SystemExit(f"alan results: no results file at {path}")
    try:
        return summarise()
    except (AssertionError, KeyError, ValueError) as error:
        raise SystemExit(f"alan results: {path} is not a results file ({error})") from error


def _interval_fields(cell: Any) -> dict[str, Any]:
    """A summary cell as JSON: its fields, with the interval's mean, low, high and level (None without one)."""
    interval = cell.interval
    fields = {key: value for key, value in dataclasses.asdict(cell).items() if key != "interval"}
    if interval is None:
        return {**fields, "mean": None, "low": None, "high": None, "level": None}
    return {**fields, "mean": interval.mean, "low": interval.low, "high": interval.high, "level": interval.level}
