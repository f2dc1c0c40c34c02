"""``alan bench [--quick] --json``: the lab's speed, size and latency figures as one JSON object."""

from __future__ import annotations

import argparse
import json
import sys
import time


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="measure the lab's speed, size and latency figures (docs/benchmarks.md explains each)",
        description="Measure, in this process one after the other: the kitchen's step + 128x128 render rate "
        "next to FrankaKitchen-v1's, f_c per frame, the world-model update and CEM planning at the paper "
        "preset's sizes, one explored trajectory at the small preset with training running, the store, "
        "and label latency with 50 concurrent clients against a live `alan serve`. --quick cuts repeats "
        "and counts (about a minute on an idle 2-core machine); the full run takes at most 15 minutes.",
    )
    parser.add_argument("--quick", action="store_true", help="fewer repeats and counts, same sizes")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object on stdout")
    parser.add_argument("--markdown", action="store_true",
                        help="print the results as docs/benchmarks.md's Markdown table instead")
    parser.add_argument("--from-json", default=None, metavar="FILE",
                        help="do not measure: render the figures saved from an earlier --json run (with --markdown)")
    parser.add_argument("--work-dir", default=None, help="where scratch databases go (a temporary directory)")
    parser.add_argument("--db-url", default=None, metavar="URL",
                        help="measure the store and the API's label writes on this PostgreSQL server (scratch "
                        "databases are made and dropped there; its user needs CREATEDB); SQLite files otherwise")
    parser.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from benchmarks.markdown import results_markdown
    from benchmarks.suite import FULL, QUICK, run_bench
    from server.settings import Settings

    if args.from_json is not None:
        with open(args.from_json) as handle:
            figures = json.load(handle)
        print(results_markdown(figures) if args.markdown else json.dumps(figures, sort_keys=True))
        return 0
    started = time.perf_counter()

    def progress(message: str) -> None:
        print(f"[bench {time.perf_counter() - started:6.1f} s] {message}", file=sys.stderr, flush=True)

    figures = run_bench(Settings.from_env(), QUICK if args.quick else FULL, work_dir=args.work_dir, progress=progress,
                        db_url=args.db_url)
    figures["quick"] = bool(args.quick)
    if args.markdown:
        print(results_markdown(figures))
    elif args.json:
        print(json.dumps(figures, sort_keys=True))
    else:
        for name, value in sorted(figures.items()):
            if isinstance(value, float):
                print(f"{name:45s} {value:12.2f}")
            elif not isinstance(value, dict):
                print(f"{name:45s} {value}")
    for name, error in figures["errors"].items():
        print(f"alan bench: {name} failed: {error}", file=sys.stderr)
    return 1 if figures["errors"] else 0
