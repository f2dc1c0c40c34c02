"""Paired by seed, how far the grid's comparisons are from a test: for each object, one method (ALAN by default)
against each other method on the seeds both finished, the per-seed differences in oracle successes, their mean
with a bootstrap 90 % interval, the exact one-sided sign-flip p-value in each direction
(``core.reproduce.stats.sign_flip_p``) and the seeds a paired test would need to find the observed mean
difference (``seeds_for_power``: one-sided 5 %, 80 % power, the normal approximation with the seeds' spread).

Seeds pair because the methods of one seed share the kitchen, its reset seeds and, on one machine and one code,
the 25 random trajectories that open each run (docs/science.md §32, ``benchmarks.warmup_check``). Issue 14's bar
compares means; it is not a test, and at three seeds none can be one: the smallest sign-flip p-value is 1/8.

    python -m benchmarks.seed_power --out docs/results/seed_power.csv
    python -m benchmarks.seed_power docs/results/exploration_replication.csv --against lexa

``--seeds`` keeps only those seeds' runs, and ``--holm ALPHA`` judges each object's comparisons as one family by
Holm's step-down rule at a family-wise ALPHA on the one-sided p of the method above the other (a ``holm`` column:
"rejected" where the method is found above, "kept" where not). That is the test docs/science.md §41 fixed before
wave 14 ran:

    python -m benchmarks.seed_power --against lexa random --seeds 0 1 2 3 4 5 --holm 0.05
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any

COLUMNS = ("preset", "kitchen", "target", "method", "against", "seeds", "differences", "mean", "low", "high",
           "p_method_above", "p_against_above", "seeds_needed")
RESULTS = Path("docs/results/exploration.csv")


def power_rows(path: Path, method: str = "alan", against: tuple[str, ...] | None = None,
               preset: str | None = "paper", seeds: tuple[int, ...] | None = None,
               holm_alpha: float | None = None) -> list[dict[str, Any]]:
    """One row per (preset, object, other method) with seeds in common (``COLUMNS``), of ``seeds`` only when given.
    ``seeds_needed`` is for the direction the observed mean points to, and empty when the mean is zero. With
    ``holm_alpha`` each row also has ``holm``: its verdict in its object's family (``core.reproduce.stats.holm``)."""
    from core.goals.results import METHOD_ORDER, TARGET_ORDER
    from core.reproduce.report import _rank
    from core.reproduce.stats import bootstrap_interval, holm, paired_test
    from core.reproduce.summary import read_results

    successes: dict[tuple[str, str, str], dict[str, dict[int, int]]] = {}
    for result in read_results(path):
        if (preset is None or result.preset == preset) and (seeds is None or result.seed in seeds):
            runs = successes.setdefault((result.preset, result.kitchen, result.target), {})
            runs.setdefault(result.method, {})[result.seed] = result.successes
    rows = []
    for key in sorted(successes, key=lambda key: (key[0], _rank(key[2], TARGET_ORDER))):
        runs = successes[key]
        if method not in runs:
            continue
        others = sorted((name for name in runs if name != method and (against is None or name in against)),
                        key=lambda name: _rank(name, METHOD_ORDER))
        family: list[dict[str, Any]] = []
        for other in others:
            shared = sorted(set(runs[method]) & set(runs[other]))
            if not shared:
                continue
            differences = [runs[method][seed] - runs[other][seed] for seed in shared]
            interval, test = bootstrap_interval(differences), paired_test(differences)
            family.append({"preset": key[0], "kitchen": key[1], "target": key[2], "method": method, "against": other,
                           "seeds": " ".join(map(str, shared)), "differences": " ".join(f"{value:+d}" for value in differences),
                           "mean": test.mean, "low": interval.low, "high": interval.high,
                           "p_method_above": test.p_above, "p_against_above": test.p_below,
                           "seeds_needed": "" if test.seeds_needed is None else test.seeds_needed})
        if holm_alpha is not None:
            for row, rejected in zip(family, holm([row["p_method_above"] for row in family], holm_alpha), strict=True):
                row["holm"] = "rejected" if rejected else "kept"
        rows.extend(family)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    judged = any("holm" in row for row in rows)
    lines = ["| object | against | seeds | differences | mean [90 % interval] | p (above) | p (below) | seeds needed |"
             + (" Holm |" if judged else ""), "|---|---|---|---|---|---|---|---|" + ("---|" if judged else "")]
    for row in rows:
        lines.append(f"| {row['target']} | {row['against']} | {row['seeds']} | {row['differences']} | "
                     f"{row['mean']:.2f} [{row['low']:.2f}, {row['high']:.2f}] | {row['p_method_above']:.3f} | "
                     f"{row['p_against_above']:.3f} | {row['seeds_needed']} |" + (f" {row['holm']} |" if judged else ""))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csv", type=Path, nargs="?", default=RESULTS, help=f"the results file (default {RESULTS})")
    parser.add_argument("--method", default="alan", help="the method compared against the others (default alan)")
    parser.add_argument("--against", nargs="+", default=None, help="only these other methods (default every one)")
    parser.add_argument("--preset", default="paper", help="only this preset's runs (default paper)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="only these seeds' runs (default all)")
    parser.add_argument("--holm", type=float, default=None, metavar="ALPHA",
                        help="judge each object's comparisons as one family by Holm at this family-wise level")
    parser.add_argument("--out", type=Path, default=None, help="also write the rows here as CSV")
    args = parser.parse_args(argv)
    if args.holm is not None and not 0 < args.holm < 1:
        parser.error(f"--holm: a level between 0 and 1, not {args.holm}")
    if not args.csv.is_file():
        raise SystemExit(f"no results file at {args.csv}")
    rows = power_rows(args.csv, args.method, tuple(args.against) if args.against else None, args.preset,
                      tuple(args.seeds) if args.seeds else None, args.holm)
    if not rows:
        raise SystemExit(f"no object where {args.method} and another method share a seed at {args.preset}"
                         + (f" on seeds {' '.join(map(str, args.seeds))}" if args.seeds else ""))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as handle:
            writer = csv.DictWriter(handle, COLUMNS + (("holm",) if args.holm is not None else ()))
            writer.writeheader()
            writer.writerows({name: f"{value:.4f}" if isinstance(value, float) else value
                              for name, value in row.items()} for row in rows)
    print(markdown(rows), file=sys.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
