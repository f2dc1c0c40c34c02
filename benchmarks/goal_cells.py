"""How much of the change image a captured goal sets: the cells of f_c(x_g, x_start) that goal reaching's default
φ (``change``, ``core.goals.features.ChangeFeatures``) compares, per object (docs/science.md §36). A goal with few
cells cannot be told from any frame that disturbed them.

    python -m benchmarks.goal_cells kitchen1/knife kitchen1/cabinet kitchen2/fridge [--size 128] [--json]

Each goal is captured as ``alan reproduce`` captures it (the scripted expert, the first of reproduce's reset seeds
that reaches it) and measured against a seeded reset of the same kitchen (the objects at rest, the arm where a trial
starts), with the shipped segmenter (or ``--data``'s, trained or shipped) and the default ``ChangeConfig``
(``core.goals.features.measure_goal_change``, which the Goals page's ``/api/goals/{id}/change`` calls too).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from benchmarks.what_moved import write_rows, write_table

COLUMNS = ("kitchen", "target", "size", "cells", "of")
START_SEED = 12345


def goal_cells(kitchen: str, target: str, size: int, segmenter: Any) -> dict[str, Any]:
    """One row: the goal's change cells against a seeded reset's frame, and the change image's size."""
    from benchmarks.goal_retrieval import captured_goal
    from core.goals.features import measure_goal_change

    change = measure_goal_change(captured_goal(kitchen, target, size).image, kitchen, target, START_SEED, segmenter)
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
    from core.change.checkpoints import SHIPPED_CHECKPOINT, load_segmenter, read_segmenter

    segmenter = load_segmenter(args.data) if args.data else read_segmenter(SHIPPED_CHECKPOINT)[0]
    rows = [goal_cells(kitchen, target, args.size, segmenter) for kitchen, target in pairs]
    if args.json:
        for row in rows:
            print(json.dumps(row))
        return 0
    write_rows(rows, None, lambda rows, handle: write_table(rows, handle, COLUMNS, 3))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
