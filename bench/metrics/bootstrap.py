"""Seeded bootstrap confidence intervals over the unit a task names (images, sequences, segments, subjects)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from bench.errors import MetricError

__all__ = ["bootstrap_ci", "bootstrap_mean_ci"]


def bootstrap_ci(units: int, statistic: Callable[[np.ndarray], float], *, seed: int, resamples: int = 1000,
                 level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap CI of ``statistic(idx)``, where ``idx (units,)`` indexes resampled units.

    Resampling whole units (not frames) keeps the dependence inside a unit, which is what makes the interval
    honest for sequence data. With one unit the interval collapses to the point value.
    """
    if units < 1:
        raise MetricError(f"bootstrap needs at least one unit, got {units}")
    if not 0 < level < 1:
        raise MetricError(f"confidence level must be in (0, 1), got {level}")
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, units, size=(resamples, units))
    stats = np.array([statistic(d) for d in draws], dtype=float)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def bootstrap_mean_ci(sums: np.ndarray, counts: np.ndarray, *, seed: int, resamples: int = 1000,
                      level: float = 0.95) -> tuple[float, float]:
    """CI of a pooled mean ``Σ sums / Σ counts`` resampled over units, vectorised.

    ``sums (U,)`` and ``counts (U,)`` are per-unit totals (for MPJPE: summed joint errors and the number of
    (frame, joint) pairs in each unit), so the resampled statistic weighs units by their size like the point
    estimate does.
    """
    sums = np.asarray(sums, dtype=float)
    counts = np.asarray(counts, dtype=float)
    if sums.shape != counts.shape or sums.ndim != 1:
        raise MetricError(f"expected per-unit sums and counts of the same shape (U,), got {sums.shape}, {counts.shape}")
    u = sums.shape[0]
    if u < 1:
        raise MetricError("bootstrap needs at least one unit, got 0")
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, u, size=(resamples, u))
    stats = sums[draws].sum(axis=1) / np.maximum(counts[draws].sum(axis=1), 1e-300)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(lo), float(hi)
