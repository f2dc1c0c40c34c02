"""``alan results``: the results file summarised over seeds (mean, bootstrap 90 % interval) and issue 14's
bar judged on it (``core.reproduce.summary``)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "results",
        help="summarise docs/results/exploration.csv over seeds and judge the exploration bar",
        description="Per (preset, object, method): the oracle successes of each finished run, their mean over "
        "seeds and a percentile-bootstrap 90 % interval (seeds resampled, 10 000 draws, fixed generator); "
        "then issue 14's bar (ALAN above LEXA and random on the cabinet, knife and fridge, seeds 0-2), "
        "judged only once every needed run has finished.",
    )
    parser.add_argument("csv", nargs="?", type=Path, default=Path("docs/results/exploration.csv"),
                        help="the results file (written by alan reproduce --results)")
    parser.add_argument("--preset", default="paper", help="the preset the bar is judged at")
    parser.add_argument("--out", type=Path, default=None, help="also write the Markdown summary here")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of Markdown")
    parser.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from core.reproduce.summary import format_summary, judge_bar, read_results, summarize

    if not args.csv.is_file():
        raise SystemExit(f"alan results: no results file at {args.csv}")
    try:
        cells = summarize(read_results(args.csv))
    except (AssertionError, KeyError, ValueError) as error:
        raise SystemExit(f"alan results: {args.csv} is not a results file ({error})") from error
    verdicts = judge_bar(cells, preset=args.preset)
    text = format_summary(cells, verdicts)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    if args.json:
        print(json.dumps({
            "cells": [{**{key: value for key, value in dataclasses.asdict(cell).items() if key != "interval"},
                       "mean": cell.interval.mean, "low": cell.interval.low, "high": cell.interval.high,
                       "level": cell.interval.level} for cell in cells],
            "bar": [dataclasses.asdict(verdict) for verdict in verdicts],
        }))
    else:
        print(text, end="")
    return 0
