"""Seeded bootstrap CIs: reproducible, containing the point estimate, degenerate with one unit."""

from __future__ import annotations

import numpy as np
import pytest

from bench.core.errors import MetricError
from bench.metrics.bootstrap import bootstrap_ci, bootstrap_mean_ci

VALUES = np.array([1.0, 2.0, 3.0, 4.0, 10.0, 6.0, 5.0, 2.5])


def _mean(idx: np.ndarray) -> float:
    return float(VALUES[idx].mean())


def test_seeded_is_reproducible_and_seed_matters():
    a = bootstrap_ci(len(VALUES), _mean, seed=7, resamples=300)
    assert a == bootstrap_ci(len(VALUES), _mean, seed=7, resamples=300)
    assert a != bootstrap_ci(len(VALUES), _mean, seed=8, resamples=300)
    sums, counts = VALUES * 3, np.full(len(VALUES), 3.0)
    b = bootstrap_mean_ci(sums, counts, seed=7, resamples=300)
    assert b == bootstrap_mean_ci(sums, counts, seed=7, resamples=300)


def test_ci_contains_point_estimate():
    lo, hi = bootstrap_ci(len(VALUES), _mean, seed=0, resamples=500)
    assert lo < VALUES.mean() < hi
    lo2, hi2 = bootstrap_mean_ci(VALUES, np.ones(len(VALUES)), seed=0, resamples=500)
    assert lo2 < VALUES.mean() < hi2
    # same draws (same seed, same units) give the same interval from both functions when every count is 1
    assert (lo2, hi2) == pytest.approx((lo, hi))
    # a wider level gives a wider interval
    lo9, hi9 = bootstrap_mean_ci(VALUES, np.ones(len(VALUES)), seed=0, resamples=500, level=0.99)
    assert lo9 <= lo2 and hi9 >= hi2


def test_pooled_mean_weighs_units_by_count():
    # unit 0: 1 element of error 10; unit 1: 9 elements of error 0 -> pooled mean 1.0, and constant units collapse
    sums, counts = np.array([10.0, 0.0]), np.array([1.0, 9.0])
    lo, hi = bootstrap_mean_ci(sums, counts, seed=1, resamples=400)
    assert 0.0 <= lo <= 1.0 <= hi <= 10.0
    assert bootstrap_mean_ci(np.array([2.0, 4.0]), np.array([1.0, 2.0]), seed=1) == (2.0, 2.0)


def test_one_unit_is_degenerate():
    assert bootstrap_ci(1, lambda idx: 3.5, seed=0, resamples=50) == (3.5, 3.5)
    assert bootstrap_mean_ci(np.array([6.0]), np.array([4.0]), seed=0, resamples=50) == (1.5, 1.5)


def test_bad_inputs():
    with pytest.raises(MetricError, match="at least one unit|units >= 1"):
        bootstrap_ci(0, _mean, seed=0)
    with pytest.raises(MetricError, match="confidence level"):
        bootstrap_ci(3, _mean, seed=0, level=95)
    with pytest.raises(MetricError, match="confidence level"):
        bootstrap_mean_ci(np.ones(3), np.ones(3), seed=0, level=1.0)
    with pytest.raises(MetricError, match="resamples"):
        bootstrap_mean_ci(np.ones(3), np.ones(3), seed=0, resamples=0)
    with pytest.raises(MetricError, match="same shape"):
        bootstrap_mean_ci(np.ones(3), np.ones(2), seed=0)
    with pytest.raises(MetricError, match="at least one unit"):
        bootstrap_mean_ci(np.ones(0), np.ones(0), seed=0)
    with pytest.raises(MetricError, match="finite"):
        bootstrap_mean_ci(np.array([1.0, np.nan]), np.ones(2), seed=0)
    with pytest.raises(MetricError, match="counts must be >= 0"):
        bootstrap_mean_ci(np.ones(2), np.array([1.0, -1.0]), seed=0)
    with pytest.raises(MetricError, match="count 0"):
        bootstrap_mean_ci(np.zeros(2), np.zeros(2), seed=0)
    with pytest.raises(MetricError, match="not finite"):
        bootstrap_ci(3, lambda idx: float("nan"), seed=0, resamples=10)
    with pytest.raises(MetricError, match="array of numbers"):
        bootstrap_mean_ci(["a"], [1.0], seed=0)
