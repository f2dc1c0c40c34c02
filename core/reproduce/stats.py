"""Intervals over seeds: the percentile bootstrap of a mean, for one figure per seed or a curve per seed.

The reproduction reports each (object, method) as the mean over its seeds with a 90 % interval from
resampling the seeds with replacement (10 000 draws, a fixed generator, so a report is reproducible).
With three seeds the bootstrap can only say so much: its distribution has at most 10 distinct means,
and the interval is the spread of those, not a guarantee. ``exact_bootstrap`` enumerates all n^n
resamples for small n; the Monte Carlo figure converges to it (tests/core/reproduce/test_stats.py).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

LEVEL = 0.9
DRAWS = 10_000
EXACT_SIGNS = 16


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


def sign_flip_p(differences: Sequence[float]) -> float:
    """The exact one-sided p-value of a paired sign-flip (randomisation) test that the mean of ``differences``
    (one per seed: method A's figure minus method B's on the same seed) is above zero.

    Under no difference each seed's difference is as likely to have had the other sign, so p is the share of the
    2^n sign assignments whose mean is at least the observed one. With n seeds the smallest p there is is 2^-n
    (0.125 at three seeds), whatever the differences. Past ``EXACT_SIGNS`` seeds the assignments are drawn
    (2^16 of them, a fixed generator) instead of enumerated."""
    array = np.asarray(differences, dtype=float)
    assert len(array) >= 1, "no differences"
    if len(array) <= EXACT_SIGNS:
        signs = np.array(list(itertools.product((1.0, -1.0), repeat=len(array))))
    else:
        signs = np.random.default_rng(0).choice((1.0, -1.0), size=(2**16, len(array)))
    means = (signs * np.abs(array)).mean(1)
    return float(np.mean(means >= array.mean() - 1e-12))


def seeds_for_power(differences: Sequence[float], alpha: float = 0.05, power: float = 0.8) -> int | None:
    """How many seeds a one-sided paired test at ``alpha`` needs to find the observed mean difference with
    probability ``power``, from the normal approximation n = ((z_(1-alpha) + z_power) · sd / mean)², with sd the
    differences' sample deviation; never fewer than the sign-flip test needs to reach ``alpha`` at all
    (ceil(log2(1/alpha)): 5 at 0.05). None when the mean is not above zero (nothing to find in that direction)
    or fewer than two seeds give no deviation. An estimate from few seeds' spread, so a planning figure only."""
    array = np.asarray(differences, dtype=float)
    if len(array) < 2 or array.mean() <= 0:
        return None
    normal = NormalDist()
    z = normal.inv_cdf(1 - alpha) + normal.inv_cdf(power)
    least = math.ceil(math.log2(1 / alpha) - 1e-12)
    return max(least, math.ceil((z * float(array.std(ddof=1)) / float(array.mean())) ** 2 - 1e-9))


@dataclass(frozen=True)
class PairedTest:
    """Paired differences (one per seed: A's figure minus B's), their mean, the exact one-sided sign-flip p-value
    of A above B and of B above A, and the seeds a paired test would need in the direction the mean points to
    (``seeds_for_power``; None at a zero mean)."""

    differences: tuple[float, ...]
    mean: float
    p_above: float
    p_below: float
    seeds_needed: int | None


def paired_test(differences: Sequence[float]) -> PairedTest:
    values = tuple(float(value) for value in differences)
    mean = float(np.mean(values))
    flipped = [-value for value in values]
    needed = seeds_for_power(values) if mean > 0 else seeds_for_power(flipped) if mean < 0 else None
    return PairedTest(values, mean, sign_flip_p(values), sign_flip_p(flipped), needed)


def holm(p_values: Sequence[float], alpha: float = 0.05) -> list[bool]:
    """Holm's step-down rule over one family of tests at a family-wise ``alpha``: the p-values are taken smallest
    first, the k-th of m (from 1) is rejected while it is at most alpha / (m - k + 1), and once one is not, neither
    is any larger. Returned in the order given: True where the null is rejected. With two tests at 0.05 the smaller
    must be at most 0.025 and the larger at most 0.05 (docs/science.md §41)."""
    assert 0 < alpha < 1, "alpha in (0, 1)"
    order = sorted(range(len(p_values)), key=lambda index: p_values[index])
    rejected = [False] * len(p_values)
    for rank, index in enumerate(order):
        if p_values[index] > alpha / (len(p_values) - rank) + 1e-12:
            break
        rejected[index] = True
    return rejected


@dataclass(frozen=True)
class Agreement:
    """Two raters' binary verdicts on the same items (here the operators' and the oracle's).

    ``kappa`` is Cohen's kappa, (p_o - p_e) / (1 - p_e) with p_e from each rater's own success rate;
    None when it is undefined (no items, or both raters gave one and the same class to every item).
    """

    count: int
    agree: int
    human_success: int
    oracle_success: int
    rate: float | None
    kappa: float | None


def agreement(pairs: Sequence[tuple[bool, bool]]) -> Agreement:
    """Agreement of (human, oracle) verdict pairs: the count, the agreeing fraction and Cohen's kappa
    (the formula of ``storage.crud.agreement.agreement_stats``, behind ``/api/labels/agreement``)."""
    count = len(pairs)
    human = sum(bool(h) for h, _ in pairs)
    oracle = sum(bool(o) for _, o in pairs)
    agree = sum(bool(h) == bool(o) for h, o in pairs)
    kappa = None
    if count:
        expected = (human * oracle + (count - human) * (count - oracle)) / count**2
        if expected < 1:
            kappa = (agree / count - expected) / (1 - expected)
    return Agreement(count, agree, human, oracle, agree / count if count else None, kappa)
