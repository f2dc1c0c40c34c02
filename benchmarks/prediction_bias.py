"""How well each run's acting world model foresaw the change its own actions made, as the run went, read from a
lab's store (``benchmarks.change_prediction`` scores a run's *final* model offline instead): per explored
trajectory the change the model expected from each executed action (``explore/predicted_change_sum``: the change
head one step ahead of the filtered state, summed over the trajectory) against the change f_c then measured
(``explore/change_sum``). A planner that maximises predicted change picks the actions its model is most
optimistic about, so a model it exploits over-predicts, and its predictions stop ranking its trajectories
(docs/science.md §32: ALAN's knife and fridge runs against LEXA's).

    python -m benchmarks.prediction_bias --db data/grid*/*/alan.db --out docs/results/prediction_bias.csv
    python -m benchmarks.prediction_bias --db data/grid/alan.db --block 25

Per run (or per ``--block`` explored trajectories): ``predicted_mean`` and ``realised_mean`` in changed 32×32
cells per trajectory, ``ratio`` their quotient (1: unbiased; empty when nothing changed), ``pearson`` and
``spearman`` the correlations over the trajectories (empty with fewer than 3, or without spread). Runs whose
actor has no model (random) record no prediction and are left out.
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

COLUMNS = ("kitchen", "target", "method", "seed", "preset", "first", "explored", "predicted_mean", "realised_mean",
           "ratio", "pearson", "spearman", "run", "name")
PREDICTED, REALISED = "explore/predicted_change_sum", "explore/change_sum"


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    if len(a) < 3 or a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def _ranks(values: np.ndarray) -> np.ndarray:
    """Ranks with ties given their mean rank."""
    order = np.argsort(values, kind="stable")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(len(values), dtype=np.float64)
    for value in np.unique(values):
        tied = values == value
        ranks[tied] = ranks[tied].mean()
    return ranks


def prediction_figures(predicted, realised) -> dict[str, float]:
    """Per-trajectory predicted and realised change sums -> the figures named in the module's docstring."""
    predicted, realised = np.asarray(predicted, dtype=np.float64), np.asarray(realised, dtype=np.float64)
    if predicted.shape != realised.shape or predicted.ndim != 1:
        raise ValueError(f"predicted and realised must be the same 1-D shape, got {predicted.shape}, {realised.shape}")
    if len(predicted) == 0:
        raise ValueError("no trajectories")
    realised_mean = float(realised.mean())
    return {"predicted_mean": float(predicted.mean()), "realised_mean": realised_mean,
            "ratio": float(predicted.mean() / realised_mean) if realised_mean > 0 else float("nan"),
            "pearson": _pearson(predicted, realised),
            "spearman": _pearson(_ranks(predicted), _ranks(realised))}


def prediction_rows(engine: sa.Engine, finished_only: bool = True, block: int | None = None) -> list[dict[str, object]]:
    """One row per run with predictions (or per ``block`` of its explored trajectories, in order)."""
    from storage.models import Metric

    rows: list[dict[str, object]] = []
    with engine.connect() as connection:
        for run in store_runs(connection, finished_only):
            values: dict[str, dict[int, float]] = {PREDICTED: {}, REALISED: {}}
            for name, step, value in connection.execute(sa.select(Metric.name, Metric.step, Metric.value).where(
                    Metric.run_id == run.id, Metric.name.in_((PREDICTED, REALISED)))):
                values[name][step] = value
            explored = [row.position for chunk in explored_blocks(connection, run, None) for row in chunk]
            # The loop writes a trajectory's figures at step index + 1.
            positions = [index for index in explored if index + 1 in values[PREDICTED] and index + 1 in values[REALISED]]
            size = block or max(len(positions), 1)
            for start in range(0, len(positions), size):
                chunk = positions[start:start + size]
                rows.append(block_row(run, chunk[0], len(chunk), prediction_figures(
                    [values[PREDICTED][index + 1] for index in chunk], [values[REALISED][index + 1] for index in chunk])))
    return rows


def write_csv(rows: list[dict[str, object]], handle) -> None:
    write_table(rows, handle, COLUMNS, 3, nan="")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    store_arguments(parser, "one row per N explored trajectories instead of one per run")
    args = parser.parse_args(argv)
    block = checked_block(args)
    rows = read_stores(args.db, lambda engine: prediction_rows(engine, finished_only=not args.all, block=block))
    write_rows(rows, args.out, write_csv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
