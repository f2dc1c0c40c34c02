"""``alan export lerobot --run R [--run R2 ...] --out DIR [--video | --images]``: stored runs as one
LeRobotDataset v3.0, through ``server.services.export`` as the dashboard's export job does, with a progress bar."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("export", help="export stored runs to other formats",
                                   description="Export stored exploration data for other tools.")
    formats = parser.add_subparsers(dest="format", required=True)
    lerobot = formats.add_parser(
        "lerobot",
        help="a LeRobotDataset v3.0 (lerobot 0.4.x reads it with LeRobotDataset(repo_id, root=DIR))",
        description="One episode per stored trajectory: observation.images.policy (RGB), observation.state "
        "(proprioception), action (7-D), observation.change (the change image) and next.done, with a task "
        "per setting and, per episode, the run, method, seed, phase, oracle verdict and every operator's "
        "current label. A run that is still exploring exports the trajectories stored when the export starts.",
    )
    lerobot.add_argument("--run", type=int, action="append", required=True, dest="runs",
                         help="a run id; repeat it to put several runs into one dataset")
    lerobot.add_argument("--out", type=Path, required=True, help="the dataset's directory (new or empty)")
    storage = lerobot.add_mutually_exclusive_group()
    storage.add_argument("--video", action="store_true", help="frames as AV1 video (smaller, lossy)")
    storage.add_argument("--images", action="store_true", help="frames as PNG images in the parquet files (the default)")
    lerobot.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    lerobot.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from core.types import Cancelled
    from server.errors import DomainError
    from server.lab import opened_database
    from server.services.export import export_lerobot
    from server.settings import Settings
    from storage.store import TrajectoryStore

    bar: Any = None

    def progress(event: dict[str, Any]) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=event["total"], desc="exporting trajectories", unit="episode", file=sys.stderr,
                       dynamic_ncols=True)
        bar.n = event["done"]
        bar.set_postfix(run=event["run_id"], refresh=True)

    try:
        with opened_database(Settings.from_env()) as engine:
            summary = export_lerobot(engine, TrajectoryStore(engine), args.runs, args.out, video=args.video,
                                     progress=progress)
    except DomainError as error:
        print(f"alan export lerobot: {error.detail}", file=sys.stderr)
        return 2
    except (Cancelled, KeyboardInterrupt):
        print("export stopped; nothing was left in --out", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(f"wrote {summary['episodes']} episodes ({summary['frames']} frames) of runs "
              f"{', '.join(map(str, summary['runs']))} to {summary['root']} in {summary['seconds']:.1f} s", file=sys.stderr)
    return 0
