"""``alan segmenter train``: render the kitchens' segmentation data, train m_phi, save it with metadata."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("segmenter", help="the robot segmenter m_phi")
    commands = parser.add_subparsers(dest="segmenter_command", required=True)
    train = commands.add_parser("train", help="render data (cached), train, save under $ALAN_DATA/models")
    train.add_argument("--out", type=Path, help="checkpoint path (default $ALAN_DATA/models/segmenter.pt)")
    train.add_argument("--train", type=int, help="random configurations per kitchen for training")
    train.add_argument("--val", type=int, help="random configurations per kitchen for validation")
    train.add_argument("--test", type=int, help="random configurations per kitchen for the test split")
    train.add_argument("--epochs", type=int, help="training epochs")
    train.add_argument("--seed", type=int, default=0, help="training seed (the data splits have their own)")
    train.add_argument("--threads", type=int, help="torch threads (default ALAN_TORCH_THREADS or half the cores)")
    train.add_argument("--json", action="store_true", help="print the checkpoint's metadata as one JSON object")
    train.set_defaults(handler=_train)


def _train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from core.change.checkpoints import model_path, train_and_save
    from core.change.dataset import DatasetConfig
    from core.change.training import TrainConfig
    from core.runtime import configure_threads
    from server.settings import Settings

    configure_threads(args.threads)
    dataset = DatasetConfig()
    sizes = {"train_configurations": args.train, "val_configurations": args.val, "test_configurations": args.test}
    dataset = replace(dataset, **{key: value for key, value in sizes.items() if value is not None})
    training = TrainConfig(seed=args.seed)
    if args.epochs is not None:
        training = replace(training, epochs=args.epochs)
    data_dir = Settings.from_env().data_dir
    path = args.out or model_path(data_dir)
    command = (
        f"alan segmenter train --train {dataset.train_configurations} --val {dataset.val_configurations}"
        f" --test {dataset.test_configurations} --epochs {training.epochs} --seed {training.seed}"
        + (f" --out {args.out}" if args.out else "")
    )
    model, metadata = train_and_save(path, data_dir, dataset, training, command=command, show_bar=True)
    summary = {key: metadata[key] for key in ("command", "sizes", "data_seeds", "val_iou", "render_seconds",
                                               "train_seconds")}
    summary["test_iou"] = metadata["test"]["iou"]
    summary["path"] = str(path)
    print(f"saved {path}: val IoU {metadata['val_iou']:.3f}, test IoU {metadata['test']['iou']:.3f}", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
    return 0
