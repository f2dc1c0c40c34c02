"""Fig. 7's layout from the committed results alone, for the `paper` grid whose stores did not outlive their
machines: six panels (one per object, three to a row), per method the mean cumulative oracle successes over seeds
with its bootstrap 90 % band, at the resolution the committed files keep.

    python -m benchmarks.grid_figure [--preset paper] [--out docs/results/exploration_grid.png]

A finished cell's successes per 25 explored trajectories are in ``docs/results/exploration_moved_blocks.csv``
(``benchmarks.merge_cells``), so a curve has a point after every block (25, 50, ..., 125 explored). Where a
(object, method) has a seed whose blocks were never merged (the runs before ``merge_cells`` kept them), only its
endpoint is drawn, from ``docs/results/exploration.csv``: the mean over seeds with its interval as an error bar, and
the legend says "endpoint only". A block row must agree with its run's row (the blocks' successes add up to the
run's and cover its explored trajectories), or nothing is drawn. ``--curves`` (default beside the figure, ``.csv``)
gets every plotted point: ``target, method, seeds, explored, mean, low, high, resolution``.

``--seeds`` draws only those seeds' runs: where some of an object's seeds never kept their blocks, a figure of the
seeds that did has curves (wave 14's cabinet at seeds 3-5, docs/science.md §41), and one of the seeds every method
shares compares the methods on the same seeds:

    python -m benchmarks.grid_figure --seeds 3 4 5 --out docs/results/exploration_grid_seeds345.png
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.goals.results import METHOD_ORDER, TARGET_ORDER, TARGET_TITLES
from core.reproduce.report import METHOD_COLOURS
from core.reproduce.stats import LEVEL, bootstrap_band
from core.reproduce.summary import read_results

RESULTS = Path("docs/results/exploration.csv")
BLOCKS = Path("docs/results/exploration_moved_blocks.csv")
OUT = Path("docs/results/exploration_grid.png")
CURVE_COLUMNS = ("target", "method", "seeds", "explored", "mean", "low", "high", "resolution")


@dataclass(frozen=True)
class GridCurve:
    """One (object, method): cumulative successes after ``explored[k]`` explored trajectories, the mean over
    ``seeds`` and its bootstrap band; ``resolution`` is "blocks" or "endpoint" (one point)."""

    target: str
    method: str
    seeds: tuple[int, ...]
    explored: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    resolution: str


def read_blocks(path: Path, preset: str) -> dict[tuple[str, str, int], list[tuple[int, int, int]]]:
    """Per (target, method, seed) of ``preset``: its blocks as (first index, explored, successes), in order."""
    blocks: dict[tuple[str, str, int], list[tuple[int, int, int]]] = {}
    if not path.is_file():
        return blocks
    with open(path, newline="") as handle:
        for row in csv.DictReader(handle):
            if row["preset"] == preset:
                blocks.setdefault((row["target"], row["method"], int(row["seed"])), []).append(
                    (int(row["first"]), int(row["explored"]), int(row["successes"])))
    return {key: sorted(rows) for key, rows in blocks.items()}


def grid_curves(results_path: Path, blocks_path: Path, preset: str = "paper",
                seeds: tuple[int, ...] | None = None) -> list[GridCurve]:
    """The curves of every (object, method) with a finished ``preset`` run (of ``seeds`` only, when given), in Fig.
    7's order; ValueError where a run's blocks disagree with its row."""
    runs = [result for result in read_results(results_path)
            if result.preset == preset and (seeds is None or result.seed in seeds)]
    blocks = read_blocks(blocks_path, preset)
    curves = []
    targets = [name for name in TARGET_ORDER if any(run.target == name for run in runs)]
    for target in targets:
        methods = [name for name in METHOD_ORDER if any(run.target == target and run.method == name for run in runs)]
        for method in methods:
            cell = sorted((run for run in runs if run.target == target and run.method == method),
                          key=lambda run: run.seed)
            cell_seeds = tuple(run.seed for run in cell)
            for run in cell:
                kept = blocks.get((target, method, run.seed))
                if kept and (sum(block[1] for block in kept) != run.explored
                             or sum(block[2] for block in kept) != run.successes):
                    raise ValueError(f"{target}/{method} seed {run.seed}: blocks count {sum(b[1] for b in kept)} "
                                     f"explored and {sum(b[2] for b in kept)} successes, its row {run.explored} and "
                                     f"{run.successes}")
            if all(blocks.get((target, method, seed)) for seed in cell_seeds) and len(
                    {tuple(block[1] for block in blocks[(target, method, seed)]) for seed in cell_seeds}) == 1:
                sizes = [block[1] for block in blocks[(target, method, cell_seeds[0])]]
                values = np.array([np.cumsum([block[2] for block in blocks[(target, method, seed)]])
                                   for seed in cell_seeds], dtype=float)
                explored, resolution = np.cumsum(sizes), "blocks"
            else:
                values = np.array([[run.successes] for run in cell], dtype=float)
                explored, resolution = np.array([min(run.explored for run in cell)]), "endpoint"
            mean, low, high = bootstrap_band(values)
            curves.append(GridCurve(target, method, cell_seeds, explored, mean, low, high, resolution))
    return curves


def plot_grid(curves: list[GridCurve], path: Path, title: str) -> None:
    """Six panels, three to a row (Fig. 7's objects in its order); an object without runs says so."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    figure, axes = plt.subplots(2, 3, figsize=(12.6, 6.8), squeeze=False)
    for axis, target in zip(axes.flat, TARGET_ORDER, strict=True):
        axis.set_title(TARGET_TITLES.get(target, target))
        panel = [curve for curve in curves if curve.target == target]
        if not panel:
            axis.text(0.5, 0.5, "no runs at this preset yet", transform=axis.transAxes, ha="center", va="center",
                      color="0.4")
            axis.set_xticks([])
            axis.set_yticks([])
            continue
        endpoints = [curve for curve in panel if curve.resolution == "endpoint"]
        for curve in panel:
            colour = METHOD_COLOURS.get(curve.method)
            seeds = f"{len(curve.seeds)} seed{'s' if len(curve.seeds) > 1 else ''}"
            if curve.resolution == "blocks":
                x = np.concatenate([[0], curve.explored])
                axis.plot(x, np.concatenate([[0], curve.mean]), color=colour, marker="o", markersize=3,
                          label=f"{curve.method.upper()} ({seeds})")
                if len(curve.seeds) > 1:
                    axis.fill_between(x, np.concatenate([[0], curve.low]), np.concatenate([[0], curve.high]),
                                      color=colour, alpha=0.18, linewidth=0)
            else:
                # Endpoints share their x: each is set a little apart so that its bar stays readable.
                dodge = 2.0 * (endpoints.index(curve) - (len(endpoints) - 1) / 2)
                axis.errorbar(curve.explored + dodge, curve.mean, yerr=[curve.mean - curve.low, curve.high - curve.mean],
                              color=colour, marker="s", markersize=5, capsize=3, linestyle="none",
                              label=f"{curve.method.upper()} ({seeds}; endpoint only)")
        top = 1.15 * max(1.0, max(float(curve.high.max()) for curve in panel))
        axis.set_ylim(-0.03 * top, top)
        axis.set_xlim(0, 1.06 * max(float(curve.explored.max()) for curve in panel))
        axis.xaxis.set_major_locator(MaxNLocator(integer=True))
        axis.yaxis.set_major_locator(MaxNLocator(integer=True))
        axis.set_xlabel("explored trajectories")
        axis.set_ylabel("cumulative coincidental successes")
        axis.grid(alpha=0.3)
        axis.legend(fontsize="x-small", loc="upper left")
    figure.suptitle(f"{title}\nmean over seeds; bands and bars: bootstrap {LEVEL:.0%} over seeds")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def write_curves(curves: list[GridCurve], path: Path) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CURVE_COLUMNS)
        for curve in curves:
            for point in range(len(curve.explored)):
                writer.writerow([curve.target, curve.method, " ".join(map(str, curve.seeds)),
                                 int(curve.explored[point]), f"{curve.mean[point]:.3f}", f"{curve.low[point]:.3f}",
                                 f"{curve.high[point]:.3f}", curve.resolution])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=RESULTS, help="exploration.csv (one row per finished run)")
    parser.add_argument("--blocks", type=Path, default=BLOCKS, help="exploration_moved_blocks.csv (per 25 explored)")
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--out", type=Path, default=OUT, help="the figure (PNG)")
    parser.add_argument("--curves", type=Path, default=None, help="the plotted points (default: --out as .csv)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="only these seeds' runs (default all)")
    args = parser.parse_args(argv)
    if not args.results.is_file():
        raise SystemExit(f"no results file at {args.results}")
    try:
        curves = grid_curves(args.results, args.blocks, args.preset, tuple(args.seeds) if args.seeds else None)
    except ValueError as error:
        raise SystemExit(str(error)) from None
    chosen = f" of seeds {' '.join(map(str, args.seeds))}" if args.seeds else ""
    if not curves:
        raise SystemExit(f"no finished {args.preset} runs{chosen} in {args.results}")
    runs = sum(len(curve.seeds) for curve in curves)
    plot_grid(curves, args.out, f"Fig. 7's layout at the {args.preset} preset: {runs} finished runs{chosen} "
                                f"({args.results.name})")
    write_curves(curves, args.curves or args.out.with_suffix(".csv"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
