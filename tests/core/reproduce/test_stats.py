"""The bootstrap interval over seeds, checked against cases worked by hand and the exact enumeration."""

import numpy as np
import pytest

from core.reproduce.stats import (
    bootstrap_band,
    bootstrap_interval,
    exact_bootstrap,
    holm,
    seeds_for_power,
    sign_flip_p,
)


def test_three_seeds_zero_zero_three_match_the_hand_worked_distribution():
    # Resampling [0, 0, 3]: the number k of 3s drawn is Binomial(3, 1/3), so the resampled mean is k
    # with P(0) = 8/27 ≈ 0.296, P(1) = 12/27, P(2) = 6/27 (cumulative 26/27 ≈ 0.963), P(3) = 1/27.
    # The 5 % quantile is 0 and the 95 % quantile is 2.
    exact = exact_bootstrap([0, 0, 3])
    assert (exact.mean, exact.low, exact.high, exact.n) == (1.0, 0.0, 2.0, 3)
    drawn = bootstrap_interval([0, 0, 3])
    assert (drawn.mean, drawn.low, drawn.high) == (1.0, 0.0, 2.0)


def test_monte_carlo_interval_converges_to_the_exact_one():
    values = [3.0, 0.0, 5.0, 1.0, 2.0]
    exact = exact_bootstrap(values)
    drawn = bootstrap_interval(values, draws=200_000)
    assert drawn.mean == pytest.approx(2.2)
    assert drawn.low == pytest.approx(exact.low, abs=0.2)
    assert drawn.high == pytest.approx(exact.high, abs=0.2)
    assert exact.low < 2.2 < exact.high


def test_identical_seeds_and_one_seed_give_a_zero_width_interval():
    assert bootstrap_interval([4, 4, 4]).format() == "4.0 [4.0, 4.0]"
    one = bootstrap_interval([7])
    assert (one.low, one.high, one.n) == (7.0, 7.0, 1)
    assert one.format() == "7.0 (1 seed)"


def test_band_resamples_whole_seed_curves():
    # Two seeds' cumulative curves: a draw takes whole rows, so each step's band lies between the seeds.
    curves = np.array([[0, 1, 2, 3], [0, 0, 0, 1]], dtype=float)
    mean, low, high = bootstrap_band(curves)
    np.testing.assert_allclose(mean, [0, 0.5, 1, 2])
    np.testing.assert_allclose(low, [0, 0, 0, 1])
    np.testing.assert_allclose(high, [0, 1, 2, 3])
    # Resampling rows keeps the ordering inside every draw: the band is monotone like the curves.
    assert np.all(np.diff(low) >= 0) and np.all(np.diff(high) >= 0)


def test_the_interval_is_reproducible_and_the_level_is_respected():
    values = [1, 4, 2, 8, 5, 7]
    assert bootstrap_interval(values) == bootstrap_interval(values)
    wide, narrow = bootstrap_interval(values, level=0.99), bootstrap_interval(values, level=0.5)
    assert wide.low <= narrow.low <= narrow.high <= wide.high


def test_the_sign_flip_p_value_counts_the_sign_assignments_worked_by_hand():
    # Three positive differences: only the observed signs reach the observed mean, 1 of 8.
    assert sign_flip_p([2, 4, 11]) == pytest.approx(1 / 8)
    # [-4, 0, 2] (mean -2/3): the assignments of (±4, ±2) give means 2, 2/3, -2/3, -2, each twice for the 0's two
    # signs; three of the four reach -2/3, so p = 6/8. In the other direction [4, 0, -2]: 2 and 2/3 reach it, 4/8.
    assert sign_flip_p([-4, 0, 2]) == pytest.approx(6 / 8)
    assert sign_flip_p([4, 0, -2]) == pytest.approx(4 / 8)
    # All zeros: every assignment ties with the observed mean.
    assert sign_flip_p([0, 0, 0]) == 1.0
    # Five positive seeds reach 1/32 < 0.05, the fewest that can.
    assert sign_flip_p([1, 2, 3, 4, 5]) == pytest.approx(1 / 32)
    # Past 16 seeds the assignments are drawn. Twenty +1s and one -1 (sum 19): a sum of at least 19 needs at most one
    # negative sign, 1 + 21 of the 2^21 assignments. Ten of each (mean 0): P(at most 10 of 20 signs negative) = 0.588.
    assert sign_flip_p([1.0] * 20 + [-1.0]) == pytest.approx(22 / 2**21, abs=2e-4)
    assert sign_flip_p([1.0] * 10 + [-1.0] * 10) == pytest.approx(0.588, abs=0.01)


def test_seeds_for_power_follows_the_normal_approximation_and_the_sign_flips_least_count():
    # [1, 3, 5]: mean 3, sd 2; z_0.95 + z_0.8 = 1.6449 + 0.8416 = 2.4865; (2.4865 · 2 / 3)² = 2.75 → 3, below the
    # five seeds a sign-flip test needs to reach 0.05 at all.
    assert seeds_for_power([1, 3, 5]) == 5
    # [1, 3, 11]: mean 5, sd 5.2915; (2.4865 · 5.2915 / 5)² = 6.92 → 7.
    assert seeds_for_power([1, 3, 11]) == 7
    # [-4.5, 0.5, 6.5]: mean 0.8333, sd 5.5076; (2.4865 · 5.5076 / 0.8333)² = 270.06 → 271.
    assert seeds_for_power([-4.5, 0.5, 6.5]) == 271
    assert seeds_for_power([0, -1, -2]) is None and seeds_for_power([3]) is None


def test_holm_steps_down_from_the_smallest_p_and_stops_at_the_first_kept():
    # Two tests at 0.05: the smaller against 0.025, the larger against 0.05 (docs/science.md §41).
    assert holm([1 / 64, 1 / 32]) == [True, True]
    assert holm([1 / 32, 1 / 64]) == [True, True]  # returned in the order given
    assert holm([1 / 64, 0.0625]) == [True, False]
    assert holm([0.03, 0.04]) == [False, False]  # each below 0.05, but the smaller is above 0.025: nothing rejected
    # Three tests: 0.01 <= 0.05/3, 0.02 <= 0.05/2, 0.04 <= 0.05; a failure at the second stops the third.
    assert holm([0.04, 0.01, 0.02]) == [True, True, True]
    assert holm([0.03, 0.001, 0.04]) == [False, True, False]  # 0.03 > 0.025 stops it: 0.04 is kept though <= 0.05
    assert holm([0.01, 0.03, 0.04], alpha=0.1) == [True, True, True]
    assert holm([]) == []
