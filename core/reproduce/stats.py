"""Intervals over seeds: the percentile bootstrap of a mean, for one figure per seed or a curve per seed.

The reproduction reports each (object, method) as the mean over its seeds with a 90 % interval from
resampling the seeds with replacement (10 000 draws, a fixed generator, so a report is reproducible).
With three seeds the bootstrap can only say so much: its distribution has at most 10 distinct means,
and the interval is the spread of those, not a guarantee. ``exact_bootstrap`` enumerates all n^n
resamples for small n; the Monte Carlo figure converges to it (tests/core/reproduce/test_stats.py).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

LEVEL = 0.9
DRAWS = 10_000


@dataclass(frozen=True)
class Interval:
    """The mean of ``n`` values and a bootstrap ``level`` interval around it (equal to the mean for n = 1)."""

    mean: float
    low: float
    high: float
    n: int
    level: float = LEVEL

    def format(self, digits: int = 1) -> str:
        if self.n < 2:
            return f"{self.mean:.{digits}f} (1 seed)"
        return f"{self.mean:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def _quantiles(means: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    tail = (1.0 - level) / 2.0
    return np.quantile(means, tail, axis=0), np.quantile(means, 1.0 - tail, axis=0)


def bootstrap_band(values: np.ndarray, level: float = LEVEL, draws: int = DRAWS, seed: int = 0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and percentile-bootstrap band of the mean over axis 0 of ``values`` (seeds, ...), per column.

    Each draw resamples whole seeds (rows) with replacement, so a curve's band comes from resampling
    seeds' curves, not single steps."""
    values = np.asarray(values, dtype=float)
    assert values.ndim >= 1 and len(values) >= 1, values.shape
    assert 0.0 < level < 1.0, level
    mean = values.mean(0)
    if len(values) == 1:
        return mean, mean.copy(), mean.copy()
    rows = np.random.default_rng(seed).integers(0, len(values), size=(draws, len(values)))
    low, high = _quantiles(values[rows].mean(1), level)
    return mean, low, high


def bootstrap_interval(values: Sequence[float], level: float = LEVEL, draws: int = DRAWS, seed: int = 0) -> Interval:
    """The mean of ``values`` (one per seed) with its percentile-bootstrap interval."""
    mean, low, high = bootstrap_band(np.asarray(values, dtype=float), level, draws, seed)
    return Interval(float(mean), float(low), float(high), len(values), level)


def exact_bootstrap(values: Sequence[float], level: float = LEVEL) -> Interval:
    """The same interval from all n^n equally likely resamples (the limit of infinitely many draws)."""
    array = np.asarray(values, dtype=float)
    assert 1 <= len(array) <= 7, "n^n resamples: small n only"
    means = np.array([array[list(rows)].mean() for rows in itertools.product(range(len(array)), repeat=len(array))])
    low, high = _quantiles(means, level)
    return Interval(float(array.mean()), float(low), float(high), len(array), level)
