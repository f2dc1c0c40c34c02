"""``alan change eval --json``: segmenter IoU on fresh renders and f_c against the simulator's truth."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("change", help="the environment change metric f_c")
    commands = parser.add_subparsers(dest="change_command", required=True)
    evaluate = commands.add_parser("eval", help="score the segmenter and f_c against simulation ground truth")
    evaluate.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    evaluate.add_argument("--segmenter", type=Path, help="checkpoint (default: the lab's, else the shipped one)")
    evaluate.add_argument("--setting", action="append", metavar="KITCHEN/TARGET",
                          help="only these settings (repeatable), e.g. kitchen1/knife; default: all six")
    evaluate.add_argument("--expert", type=int, default=1, help="expert episodes per setting")
    evaluate.add_argument("--robot-only", type=int, default=1, help="robot-only episodes per setting")
    evaluate.add_argument("--steps", type=int, default=20, help="steps per episode")
    evaluate.add_argument("--seed", type=int, default=6000,
                          help="seed of the validation episodes (the defaults of f_c were tuned on 5000)")
    evaluate.add_argument("--iou-configurations", type=int, default=10,
                          help="fresh random configurations per kitchen for the segmenter's IoU")
    evaluate.add_argument("--iou-seed", type=int, default=7000, help="seed of those fresh renders")
    evaluate.add_argument("--threads", type=int, help="torch threads (default ALAN_TORCH_THREADS or half the cores)")
    evaluate.set_defaults(handler=_evaluate)


def _evaluate(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from core.change.checkpoints import lab_checkpoint, split_figures
    from core.change.dataset import DatasetConfig, render_split
    from core.change.episodes import ALL_SETTINGS, EpisodeConfig, load_episodes
    from core.change.evaluation import evaluate_change
    from core.change.metric import ChangeConfig
    from core.change.segmenter import read_segmenter
    from core.runtime import configure_threads
    from server.settings import Settings

    configure_threads(args.threads)
    settings: tuple[tuple[str, str], ...] = ALL_SETTINGS
    if args.setting:
        requested = tuple(tuple(item.split("/", 1)) for item in args.setting)
        unknown = [setting for setting in requested if setting not in ALL_SETTINGS]
        if unknown:
            print(f"unknown settings {unknown}; choose from {['/'.join(s) for s in ALL_SETTINGS]}", file=sys.stderr)
            return 2
        settings = tuple((kitchen, target) for kitchen, target in requested)
    data_dir = Settings.from_env().data_dir
    path = args.segmenter or lab_checkpoint(data_dir)
    if path is None or not path.exists():
        print("no segmenter checkpoint: run `alan segmenter train` first", file=sys.stderr)
        return 1
    segmenter, metadata = read_segmenter(path)

    # The segmenter on renders it has never seen (a seed of their own)
    kitchens = tuple(sorted({kitchen for kitchen, _ in settings}))
    fresh = DatasetConfig(kitchens=kitchens, test_configurations=args.iou_configurations, test_seed=args.iou_seed)
    held_out = split_figures(segmenter, render_split(fresh, "test", show_bar=True))

    # f_c against the simulator's truth on expert and robot-only episodes
    episodes_config = EpisodeConfig(settings=settings, expert=args.expert, robot_only=args.robot_only,
                                    steps=args.steps, seed=args.seed)
    episodes = load_episodes(episodes_config, data_dir / "cache", show_bar=True)
    change_config = ChangeConfig()
    figures = evaluate_change(episodes, segmenter, change_config)

    learned = figures["first/learned_mask"]
    false_positives, detection = learned["robot_only_false_positive_rate"], learned["detection_rate"]
    result = {
        "segmenter": {
            "path": str(path),
            "command": metadata.get("command"),
            "val_iou": metadata.get("val_iou"),
            "held_out": held_out,
        },
        "change": figures,
        "goals": {
            "segmenter_iou_at_least_0.90": held_out["iou"] >= 0.90,
            "robot_only_false_positives_at_most_1pct": false_positives is not None and false_positives <= 0.01,
            "detection_rate_at_least_90pct": detection is not None and detection >= 0.90,
        },
        "config": {"change": asdict(change_config), "episodes": asdict(episodes_config)},
    }
    print(
        f"segmenter IoU {held_out['iou']:.3f} on {held_out['images']} fresh renders; f_c precision "
        f"{learned['precision']:.3f} recall {learned['recall']:.3f} robot-only FP {false_positives} "
        f"detection {detection}; "
        f"{figures['ms_per_frame']:.1f} ms/frame ({figures['cpu_ms_per_frame']:.1f} CPU)",
        file=sys.stderr,
    )
    if args.json:
        print(json.dumps(result, allow_nan=False))
    return 0
