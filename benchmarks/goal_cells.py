"""How much of the change image a captured goal sets: the cells of f_c(x_g, x_start) that goal reaching's default
φ (``change``, ``core.goals.features.ChangeFeatures``) compares, per object (docs/science.md §36). A goal with few
cells cannot be told from any frame that disturbed them.

    python -m benchmarks.goal_cells kitchen1/knife kitchen1/cabinet kitchen2/fridge [--size 128] [--json]

Each goal is captured as ``alan reproduce`` captures it (the scripted expert, the first of reproduce's reset seeds
that reaches it) and measured against a seeded reset of the same kitchen (the objects at rest, the arm where a trial
starts), with the lab's segmenter (trained or shipped, under ``--data``) and the default ``ChangeConfig``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.what_moved import write_rows, write_table

COLUMNS = ("kitchen", "target", "size", "cells", "of")
START_SEED = 12345


def goal_cells(kitchen: str, target: str, size: int, data_dir: Path) -> dict[str, Any]:
    """One row: the goal's change cells against a seeded reset's frame, and the change image's size."""
    from benchmarks.goal_retrieval import captured_goal
    from core.change import change_images
    from core.change.checkpoints import load_or_train_segmenter
    from core.change.metric import ChangeConfig
    from core.kitchen import AlanKitchenEnv

    goal = captured_goal(kitchen, target, size)
    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=size)
    try:
        start, _ = env.reset(seed=START_SEED)
    finally:
        env.close()
    segmenter = load_or_train_segmenter(data_dir)
    change = change_images(np.stack([start, goal.image]), segmenter, ChangeConfig(), reference="first")[1]
    return {"kitchen": kitchen, "target": target, "size": size, "cells": int(change.sum()), "of": int(change.size)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("objects", nargs="+", help="KITCHEN/TARGET, e.g. kitchen1/knife")
    parser.add_argument("--size", type=int, default=128, help="image size (the paper preset's 128)")
    parser.add_argument("--data", type=Path, default=None, help="a data folder with a trained segmenter "
                        "(default: the shipped one)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    pairs = [item.split("/", 1) for item in args.objects]
    if any(len(pair) != 2 for pair in pairs):
        raise SystemExit("objects are KITCHEN/TARGET, e.g. kitchen1/knife")
    with tempfile.TemporaryDirectory() as scratch:
        rows = [goal_cells(kitchen, target, args.size, args.data or Path(scratch)) for kitchen, target in pairs]
    if args.json:
        for row in rows:
            print(json.dumps(row))
        return 0
    write_rows(rows, None, lambda rows, handle: write_table(rows, handle, COLUMNS, 3))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
