"""Uncertainty of a study's accuracies: intervals over folds and objects, paired tests.

A k-fold study gives one accuracy per fold; its mean comes with a Student-t interval over the
folds (k - 1 degrees of freedom, the usual cross-validation summary, which treats the folds as
independent and so is somewhat optimistic). The bootstrap over objects resamples the test
objects with replacement and recomputes the pooled accuracy, because objects, not samples, are
the independent units of a material study. Attention against random is a paired comparison:
both strategies see the same objects (and, by object, the same folds), so the test is a
sign-flip permutation test of the per-fold or per-object differences, exact when every sign
pattern can be enumerated.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: Most sign patterns a permutation test enumerates exactly (2**16); beyond, it draws at random.
EXACT_PERMUTATIONS = 1 << 16


@dataclass(frozen=True)
class Interval:
    """A mean with its interval, e.g. over folds."""

    mean: float
    low: float
    high: float
    count: int  # values the interval is computed from

    def as_dict(self) -> dict:
        return {"mean": self.mean, "ci_low": self.low, "ci_high": self.high, "count": self.count}


def t_interval(
    values: Sequence[float], confidence: float = 0.95, limits: tuple[float, float] = (-np.inf, np.inf)
) -> Interval:
    """Return the mean of ``values`` with its Student-t interval (nan bounds for fewer than two values).

    The bounds are clipped to ``limits``, the range the quantity can take (an accuracy's [0, 1]).
    """
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=np.float64)
    if not x.size:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    mean = float(x.mean())
    if x.size < 2:
        return Interval(mean, float("nan"), float("nan"), int(x.size))
    half = float(stats.t.ppf(0.5 + confidence / 2.0, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))
    low, high = np.clip([mean - half, mean + half], *limits)
    return Interval(mean, float(low), float(high), int(x.size))


def bootstrap_accuracy(
    correct: Mapping[str, tuple[int, int]],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> Interval:
    """Return the pooled accuracy with a percentile bootstrap interval over objects.

    ``correct`` maps each object to (correct predictions, predictions) on it.
    """
    if not correct:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    hits, totals = (np.array(column, dtype=np.float64) for column in zip(*correct.values(), strict=True))
    rows = rng.integers(0, len(hits), size=(n_resamples, len(hits)))
    resampled = hits[rows].sum(axis=1) / np.maximum(totals[rows].sum(axis=1), 1.0)
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(resampled, [tail, 1.0 - tail])
    return Interval(float(hits.sum() / totals.sum()), float(low), float(high), len(hits))


def bootstrap_mean(
    values: Sequence[float], rng: np.random.Generator, n_resamples: int = 2000, confidence: float = 0.95
) -> Interval:
    """Return the mean of ``values`` (e.g. per-object differences) with a percentile bootstrap interval."""
    x = np.asarray(values, dtype=np.float64)
    if not x.size:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    means = x[rng.integers(0, x.size, size=(n_resamples, x.size))].mean(axis=1)
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail])
    return Interval(float(x.mean()), float(low), float(high), int(x.size))


@dataclass(frozen=True)
class PermutationTest:
    """A two-sided sign-flip test of paired differences against a mean of zero."""

    mean_difference: float
    p_value: float
    permutations: int  # sign patterns evaluated
    exact: bool  # every pattern was enumerated

    def as_dict(self) -> dict:
        return {
            "mean_difference": self.mean_difference,
            "p_value": self.p_value,
            "permutations": self.permutations,
            "exact": self.exact,
        }


def paired_permutation_test(
    differences: Sequence[float], rng: np.random.Generator, n_permutations: int = 10000
) -> PermutationTest:
    """Test whether paired differences (attention minus random) have a mean other than zero.

    Under the null hypothesis each difference is as likely to have the other sign, so the
    p-value is the share of sign patterns whose mean is at least as far from zero as the
    observed one (the observed pattern included). With at most ``EXACT_PERMUTATIONS`` patterns
    they are all enumerated; otherwise ``n_permutations`` are drawn.
    """
    d = np.asarray(differences, dtype=np.float64)
    if not d.size:
        return PermutationTest(float("nan"), float("nan"), 0, True)
    observed = abs(d.mean())
    exact = 2**d.size <= EXACT_PERMUTATIONS
    if exact:
        signs = np.array(list(itertools.product((1.0, -1.0), repeat=d.size)))
    else:
        signs = rng.choice((1.0, -1.0), size=(n_permutations, d.size))
        signs[0] = 1.0  # the observed pattern counts, so p is never 0
    means = np.abs((signs * d).mean(axis=1))
    tolerance = 1e-12 * max(1.0, observed)
    p_value = float(np.mean(means >= observed - tolerance))
    return PermutationTest(float(d.mean()), p_value, len(signs), exact)
