"""The study's statistics: intervals over folds, bootstrap over objects, the paired permutation test."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from vamat_classify.core.statistics import (
    bootstrap_accuracy,
    bootstrap_mean,
    paired_permutation_test,
    t_interval,
)


def test_t_interval_matches_the_textbook_formula() -> None:
    values = [0.6, 0.7, 0.8, 0.75, 0.65]
    interval = t_interval(values)
    half = stats.t.ppf(0.975, 4) * np.std(values, ddof=1) / np.sqrt(5)
    assert interval.mean == pytest.approx(0.7)
    assert (interval.low, interval.high) == pytest.approx((0.7 - half, 0.7 + half))
    assert interval.count == 5


def test_t_interval_of_one_value_has_no_bounds() -> None:
    interval = t_interval([0.5])
    assert interval.mean == 0.5 and np.isnan(interval.low) and np.isnan(interval.high)


def test_paired_permutation_test_matches_a_hand_computed_case() -> None:
    # Differences 0.1, 0.2, -0.05: of the 8 sign patterns, the sums are +-0.25, +-0.35, +-0.15, +-0.05;
    # four of them (|sum| >= 0.25) are as far from zero as the observed 0.25, so p = 4 / 8.
    test = paired_permutation_test([0.1, 0.2, -0.05], np.random.default_rng(0))
    assert test.exact and test.permutations == 8
    assert test.mean_difference == pytest.approx(0.25 / 3)
    assert test.p_value == pytest.approx(0.5)


def test_permutation_test_of_consistent_differences_is_small_and_of_none_is_one() -> None:
    rng = np.random.default_rng(0)
    assert paired_permutation_test([0.1] * 5, rng).p_value == pytest.approx(2 / 32)
    assert paired_permutation_test([0.0] * 5, rng).p_value == 1.0


def test_large_permutation_tests_draw_and_count_the_observed_pattern() -> None:
    test = paired_permutation_test(np.full(40, 0.1), np.random.default_rng(1), n_permutations=999)
    assert not test.exact and test.permutations == 999
    assert 0 < test.p_value <= 0.01


def test_bootstrap_over_objects_pools_and_brackets() -> None:
    correct = {f"o{i}": (i % 4, 3) for i in range(40)}
    interval = bootstrap_accuracy(correct, np.random.default_rng(0), n_resamples=500)
    pooled = sum(c for c, _ in correct.values()) / sum(n for _, n in correct.values())
    assert interval.mean == pytest.approx(pooled)
    assert interval.low < pooled < interval.high and interval.count == 40
    same = bootstrap_accuracy({"a": (2, 4), "b": (2, 4)}, np.random.default_rng(0), n_resamples=50)
    assert (same.low, same.high) == (0.5, 0.5)


def test_bootstrap_mean_is_seeded() -> None:
    values = np.random.default_rng(3).normal(size=30)
    first = bootstrap_mean(values, np.random.default_rng(7))
    assert first == bootstrap_mean(values, np.random.default_rng(7))
    assert first.low < values.mean() < first.high


def test_t_interval_is_clipped_to_the_quantity_s_range() -> None:
    interval = t_interval([0.0, 1.0], limits=(0.0, 1.0))
    assert (interval.low, interval.high) == (0.0, 1.0) and interval.mean == 0.5
