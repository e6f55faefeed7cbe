"""Hip and knee angles from 3D joints, their RMSE, and the detection rate over a confidence threshold.

Paper 002 (section 3.7, Fig. 5; reference metrics.md b.4, the keypoint "hinge angle" family): each angle is the
angle at a middle joint ``b`` between the segments ``u = a − b`` and ``v = c − b``,
``θ = atan2(‖u × v‖, u · v)`` in degrees, in [0°, 180°]. Hip = shoulder–hip–knee, knee = hip–knee–ankle, on
each side. The error is ``RMSE = sqrt(mean_t wrap(θ̂_t − θ_t)²)`` in degrees with ``wrap`` into (−180°, 180°].

A part is *absent* when its confidence (maximum belief) is below ``ε``; an angle is *detected* in a frame when
all three of its joints have confidence ``>= ε``. The detection rate is the fraction of frames in which the angle
is detected, and the RMSE is taken over detected frames only; Fig. 5 plots both against ``ε``.

Shapes: ``T`` frames, ``J`` joints, ``A`` angles, ``E`` thresholds. Positions in metres (any unit: angles do not
depend on it), confidences in [0, 1], angles in degrees.
"""

from __future__ import annotations


import numpy as np

from bench.core.errors import MetricError
from bench.core.arrays import as_float_array
from bench.metrics.base import Metric
from bench.geometry.angles import wrap_degrees

__all__ = [
    "angle_rmse",
    "mean_angle_rmse",
    "detection_rate",
    "rmse_at_threshold",
    "threshold_curves",
    "mean_angle_rmse_at",
    "mean_detection_rate",
    "ANGLE_RMSE",
    "ANGLE_DETECTION_RATE",
]


def _angle_pair(pred: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = as_float_array(pred, "pred")
    t = as_float_array(target, "target")
    if t.ndim != 2:
        raise MetricError(f"expected angles of shape (T, A) degrees, got targets of shape {t.shape}")
    if p.shape != t.shape:
        raise MetricError(f"expected predicted and target angles of the same shape (T, A), got {p.shape} and {t.shape}")
    if t.shape[1] == 0:
        raise MetricError(f"expected at least one angle column, got shape {t.shape}")
    if not np.isfinite(t).all():
        raise MetricError(f"target angles contain {int((~np.isfinite(t)).sum())} non-finite values; drop those "
                          f"frames first")
    return p, t


def _squared_errors(p: np.ndarray, t: np.ndarray, scored: np.ndarray) -> np.ndarray:
    """Wrapped squared errors ``(T, A)``, 0 where not scored; a non-finite prediction in a scored frame raises."""
    bad = scored & ~np.isfinite(p)
    if bad.any():
        f, a = np.argwhere(bad)[0]
        raise MetricError(f"predicted angles are non-finite in {int(bad.sum())} scored (frame, angle) places, "
                          f"first at frame {f}, angle {a}; give those frames a confidence below the threshold")
    with np.errstate(invalid="ignore"):
        return np.where(scored, wrap_degrees(p - t) ** 2, 0.0)


def angle_rmse(pred: np.ndarray, target: np.ndarray, *, detected: np.ndarray | None = None) -> np.ndarray:
    """RMSE per angle ``(A,)`` degrees of ``pred`` against ``target`` ``(T, A)`` degrees, errors wrapped.

    ``detected (T, A)`` bool: only those frames are scored (NaN for an angle with none). Without it every frame
    is scored and a non-finite prediction raises: use the thresholded functions to treat misses as undetected.

    >>> angle_rmse(np.array([[10.0], [350.0]]), np.array([[0.0], [0.0]]))
    array([10.])
    """
    p, t = _angle_pair(pred, target)
    if detected is None:
        scored = np.ones(t.shape, dtype=bool)
    else:
        scored = np.asarray(detected)
        if scored.shape != t.shape or scored.dtype != bool:
            raise MetricError(f"expected a boolean detected mask of shape {t.shape}, got {scored.dtype} {scored.shape}")
    if t.shape[0] == 0:
        raise MetricError("expected at least one frame, got 0")
    sq = _squared_errors(p, t, scored)
    n = scored.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.sqrt(sq.sum(axis=0) / np.maximum(n, 1)), np.nan)


def mean_angle_rmse(pred: np.ndarray, target: np.ndarray) -> float:
    """Uniform mean over angles of :func:`angle_rmse` (degrees), i.e. the mean of the per-angle RMSEs."""
    return float(angle_rmse(pred, target).mean())


def _angle_conf(angle_conf: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    c = as_float_array(angle_conf, "angle_conf")
    if c.shape != shape:
        raise MetricError(f"expected per-angle confidences of shape {shape} (T, A) (see angle_confidence), "
                          f"got {c.shape}")
    return c


def _epsilons(epsilons: np.ndarray) -> np.ndarray:
    e = as_float_array(epsilons, "epsilons")
    if e.ndim != 1 or e.shape[0] == 0:
        raise MetricError(f"expected a non-empty 1-D array of thresholds, got shape {e.shape}")
    if not np.isfinite(e).all():
        raise MetricError("thresholds must be finite")
    return e


def detection_rate(angle_conf: np.ndarray, epsilon: float) -> np.ndarray:
    """Fraction of frames ``(A,)`` in which each angle is detected (``angle_conf >= epsilon``), from ``(T, A)``.

    >>> detection_rate(np.array([[0.1, 0.9], [0.5, 0.9]]), 0.2)
    array([0.5, 1. ])
    """
    c = as_float_array(angle_conf, "angle_conf")
    if c.ndim != 2 or c.shape[0] == 0:
        raise MetricError(f"expected per-angle confidences of shape (T, A) with T >= 1, got {c.shape}")
    with np.errstate(invalid="ignore"):
        return (c >= float(_epsilons(np.array([epsilon]))[0])).mean(axis=0)


def rmse_at_threshold(pred: np.ndarray, target: np.ndarray, angle_conf: np.ndarray,
                      epsilon: float) -> tuple[np.ndarray, np.ndarray]:
    """``(rmse (A,) degrees, detection rate (A,))`` at one threshold ``epsilon`` (paper 002 uses 0.2).

    ``pred``, ``target`` ``(T, A)`` degrees; ``angle_conf (T, A)`` from :func:`angle_confidence`. Predictions may
    be NaN where not detected. RMSE is NaN for an angle never detected.
    """
    rmse, rate = threshold_curves(pred, target, angle_conf, np.array([epsilon], dtype=np.float64))
    return rmse[0], rate[0]


def threshold_curves(pred: np.ndarray, target: np.ndarray, angle_conf: np.ndarray,
                     epsilons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 5: ``(rmse (E, A) degrees, detection rate (E, A))`` for every threshold in ``epsilons (E,)``.

    Vectorised: one ``(E, T, A)`` comparison. A prediction that is non-finite where it is detected at the
    *lowest* threshold raises (the confidence claims a part the method did not locate).

    >>> p = np.array([[10.0], [40.0]]); t = np.zeros((2, 1)); c = np.array([[0.9], [0.3]])
    >>> rmse, rate = threshold_curves(p, t, c, np.array([0.2, 0.5, 0.95]))
    >>> rmse[:, 0].round(4).tolist(), rate[:, 0].tolist()
    ([29.1548, 10.0, nan], [1.0, 0.5, 0.0])
    """
    p, t = _angle_pair(pred, target)
    if t.shape[0] == 0:
        raise MetricError("expected at least one frame, got 0")
    c = _angle_conf(angle_conf, t.shape)
    e = _epsilons(epsilons)
    with np.errstate(invalid="ignore"):
        detected = c[None, :, :] >= e[:, None, None]  # (E, T, A)
    sq = _squared_errors(p, t, detected.any(axis=0))
    n = detected.sum(axis=1)  # (E, A)
    s = np.einsum("eta,ta->ea", detected.astype(np.float64), sq)
    with np.errstate(invalid="ignore", divide="ignore"):
        rmse = np.where(n > 0, np.sqrt(s / np.maximum(n, 1)), np.nan)
    return rmse, n / t.shape[0]


def mean_angle_rmse_at(pred: np.ndarray, target: np.ndarray, angle_conf: np.ndarray, epsilon: float = 0.2) -> float:
    """Mean over angles of the RMSE (degrees) of :func:`rmse_at_threshold`; angles never detected are left out,
    and NaN when none is detected."""
    rmse, _ = rmse_at_threshold(pred, target, angle_conf, epsilon)
    return float(np.nanmean(rmse)) if np.isfinite(rmse).any() else float("nan")


def mean_detection_rate(angle_conf: np.ndarray, epsilon: float = 0.2) -> float:
    """Mean over angles of :func:`detection_rate` (fraction of frames)."""
    return float(detection_rate(angle_conf, epsilon).mean())


ANGLE_RMSE = Metric("angle_rmse", "lower", "deg",
                    "mean over the 4 hip/knee angles of the RMSE over detected frames (confidence >= eps 0.2)",
                    mean_angle_rmse_at, reference="paper 002 section 3.7 (no reference code)")
ANGLE_DETECTION_RATE = Metric("angle_detection_rate", "higher", "fraction",
                              "fraction of frames in which an angle is detected (confidence >= eps 0.2), mean over "
                              "the 4 angles",
                              mean_detection_rate, reference="paper 002 section 3.7 (no reference code)")
