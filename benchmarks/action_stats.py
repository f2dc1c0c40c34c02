"""How each method's executed actions look, read from a lab's store: their size, how often a translation
command is near its limit, and how consistent consecutive commands are. A door is pulled open, or a knife lifted,
by many steps of large commands in one direction; small commands that change direction every step do not get
there however well they are aimed (docs/science.md §31: ALAN's fridge and knife runs against LEXA's).

    python -m benchmarks.action_stats --db data/grid*/*/alan.db --out docs/results/action_stats.csv
    python -m benchmarks.action_stats --db data/grid/alan.db --block 25

Per run (or per ``--block`` explored trajectories): ``translation_mean`` is the mean |a| over the three
translation components (1 is the 5 cm a step's limit); ``saturated`` the share of translation components with
|a| > ``SATURATED``; ``lag1`` the lag-1 autocorrelation of the six arm components within a trajectory (each
trajectory's own mean removed), averaged over trajectories (random actions give about 0); ``gripper_flips`` the
share of steps whose gripper command changed sign from the step before.
"""

from __future__ import annotations

import argparse

import numpy as np
import sqlalchemy as sa

from benchmarks.what_moved import (
    block_row,
    checked_block,
    explored_blocks,
    read_stores,
    store_arguments,
    store_runs,
    write_rows,
    write_table,
)

COLUMNS = ("kitchen", "target", "method", "seed", "preset", "first", "explored", "translation_mean", "saturated",
           "lag1", "gripper_flips", "run", "name")
SATURATED = 0.7


def action_figures(actions: np.ndarray) -> dict[str, float]:
    """(N, T, 7) actions of N trajectories -> the figures named in the module's docstring."""
    actions = np.asarray(actions, dtype=np.float64)
    if actions.ndim != 3 or actions.shape[2] != 7 or actions.shape[1] < 2:
        raise ValueError(f"actions must be (N, T >= 2, 7), got {actions.shape}")
    translation = np.abs(actions[:, :, :3])
    arm = actions[:, :, :6] - actions[:, :, :6].mean(axis=1, keepdims=True)
    variance = (arm ** 2).sum(axis=1)
    lag1 = (arm[:, 1:] * arm[:, :-1]).sum(axis=1) / np.where(variance > 0, variance, np.nan)
    closing = actions[:, :, 6] > 0
    return {"translation_mean": float(translation.mean()), "saturated": float((translation > SATURATED).mean()),
            "lag1": float(np.nanmean(lag1)) if np.isfinite(lag1).any() else float("nan"),
            "gripper_flips": float((closing[:, 1:] != closing[:, :-1]).mean())}


def action_rows(engine: sa.Engine, finished_only: bool = True, block: int | None = None) -> list[dict[str, object]]:
    """One row per run (or per ``block`` of its explored trajectories, in order)."""
    from storage.codecs import decode_array
    from storage.models import TrajectoryArrays

    rows: list[dict[str, object]] = []
    with engine.connect() as connection:
        for run in store_runs(connection, finished_only):
            for chunk in explored_blocks(connection, run, block, TrajectoryArrays.actions):
                rows.append(block_row(run, chunk[0].position, len(chunk),
                                      action_figures(np.stack([decode_array(row.actions) for row in chunk]))))
    return rows


def write_csv(rows: list[dict[str, object]], handle) -> None:
    write_table(rows, handle, COLUMNS, 3)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    store_arguments(parser, "one row per N explored trajectories instead of one per run")
    args = parser.parse_args(argv)
    block = checked_block(args)
    write_rows(read_stores(args.db, lambda engine: action_rows(engine, finished_only=not args.all, block=block)),
               args.out, write_csv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
