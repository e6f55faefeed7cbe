"""Sequence comparisons of paper 000: per-action tracking accuracy, the pose-curve fit rate and DTW.

``T`` frames; sequences are ``(N,)`` or ``(N, D)`` in the caller's units (pixels, metres, degrees).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Literal, Sequence

import numpy as np
from scipy.spatial.distance import cdist

from bench.core.errors import MetricError
from bench.core.arrays import as_float_array
from bench.metrics.base import Metric

__all__ = [
    "ActionAccuracy", "action_tracking_accuracy",
    "dtw_path", "dtw_distance", "normalised_dtw", "pose_curve_deviation", "pose_curve_fit_rate",
    "ACTION_TRACKING_ACCURACY", "POSE_CURVE_FIT_RATE", "DTW", "NORMALISED_DTW",
]

# ---------------------------------------------------------------------------------------------------------------
# Per-action tracking accuracy (paper 000, Figure 8: jump, spin, Thomas total spin)


@dataclass(frozen=True, slots=True)
class ActionAccuracy:
    accuracy: float   # weighted mean per-frame correctness over the action's scored frames, in [0, 1]
    n_frames: int     # scored frames (finite correctness, weight > 0)
    n_segments: int   # maximal runs of consecutive frames carrying the label
    weight: float     # total weight (e.g. GT joints) behind the accuracy


def action_tracking_accuracy(labels: Sequence[str], correct: np.ndarray, *, weights: np.ndarray | None = None,
                             ignore: Iterable[str] = ("",)) -> dict[str, ActionAccuracy]:
    """Tracking accuracy per action: ``{action: ActionAccuracy}`` from per-frame labels and correctness.

    ``labels``: ``(T,)`` action of each frame (``ignore`` labels, e.g. "" for transitions, are left out).
    ``correct``: ``(T,)`` per-frame correctness in [0, 1], NaN where the frame is not scored — e.g.
    ``PoseTrackingResult.frame_correct()``, the fraction of GT joints matched at PCKh 0.5 without an identity
    switch. ``weights``: ``(T,)`` >= 0, e.g. ``frame_objects.sum(1)``, so the accuracy pools joint-frames
    (a frame with 15 visible joints counts 15 times); default 1 per frame. Paper 000 reports one such accuracy
    per action segment type (94.8 % jump, 93.4 % spin, 96.12 % Thomas total spin).
    """
    lab = np.asarray(labels, dtype=object).reshape(-1)
    c = as_float_array(correct, "correct").reshape(-1)
    w = np.ones_like(c) if weights is None else as_float_array(weights, "weights").reshape(-1)
    if not (len(lab) == len(c) == len(w)):
        raise MetricError(f"expected labels, correct and weights of the same length T, got {len(lab)}, {len(c)}, "
                          f"{len(w)}")
    ok = np.isfinite(c)
    if ((c[ok] < 0) | (c[ok] > 1)).any():
        raise MetricError(f"expected per-frame correctness in [0, 1], found [{c[ok].min():g}, {c[ok].max():g}]")
    if not np.isfinite(w).all() or (w < 0).any():
        raise MetricError("expected finite weights >= 0")
    skip = set(ignore)
    starts = np.r_[True, lab[1:] != lab[:-1]] if len(lab) else np.zeros(0, bool)
    out = {}
    for action in dict.fromkeys(lab.tolist()):  # first-seen order
        if action in skip:
            continue
        is_a = lab == action
        use = is_a & ok & (w > 0)
        tot = float(w[use].sum())
        out[str(action)] = ActionAccuracy(accuracy=float((w[use] * c[use]).sum() / tot) if tot > 0 else float("nan"),
                                          n_frames=int(use.sum()), n_segments=int((starts & is_a).sum()), weight=tot)
    return out


# ---------------------------------------------------------------------------------------------------------------
# DTW and the pose-curve fit rate (paper 000, Figure 7)


def _sequence(x: np.ndarray, name: str) -> np.ndarray:
    a = as_float_array(x, name)
    a = a[:, None] if a.ndim == 1 else a
    if a.ndim != 2 or a.shape[0] == 0:
        raise MetricError(f"{name}: expected a non-empty sequence of shape (N,) or (N, D), got {a.shape}")
    if not np.isfinite(a).all():
        raise MetricError(f"{name}: contains {int((~np.isfinite(a)).sum())} non-finite values; "
                          f"interpolate or drop those frames first")
    return a


def _dtw_table(a: np.ndarray, b: np.ndarray, window: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative cost ``(N+1, M+1)`` and local cost ``(N, M)`` (Euclidean per frame)."""
    if a.shape[1] != b.shape[1]:
        raise MetricError(f"expected sequences with the same number of channels D, got {a.shape[1]} and {b.shape[1]}")
    n, m = len(a), len(b)
    cost = cdist(a, b)  # (N, M)
    if window is not None:
        if window < abs(n - m):
            raise MetricError(f"Sakoe-Chiba window {window} admits no path between lengths {n} and {m}; "
                              f"expected window >= |N - M| = {abs(n - m)}")
        ii, jj = np.indices((n, m))
        cost = np.where(np.abs(ii - jj) <= window, cost, np.inf)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    # sweep anti-diagonals i + j = k: every cell on one depends only on the two before, so each is one vector
    # op and the sums are formed in exactly the order of the textbook double loop
    for k in range(2, n + m + 1):
        i = np.arange(max(1, k - m), min(n, k - 1) + 1)
        j = k - i
        acc[i, j] = cost[i - 1, j - 1] + np.minimum(np.minimum(acc[i - 1, j - 1], acc[i - 1, j]), acc[i, j - 1])
    return acc, cost


def dtw_path(a: np.ndarray, b: np.ndarray, *, window: int | None = None) -> tuple[float, np.ndarray]:
    """DTW distance and optimal warping path of ``a (N, D)`` and ``b (M, D)`` (1-D input is ``D = 1``).

    Classic DTW: local cost = Euclidean distance of two frames (units of the input), steps (1,0), (0,1), (1,1)
    with weight 1, path from (0, 0) to (N-1, M-1). ``window``: Sakoe-Chiba band ``|i - j| <= window`` frames.
    The path is ``(L, 2)`` index pairs; among equal-cost predecessors backtracking prefers the diagonal.
    """
    x, y = _sequence(a, "a"), _sequence(b, "b")
    acc, _ = _dtw_table(x, y, window)
    i, j = len(x), len(y)
    path = [(i - 1, j - 1)]
    while (i, j) != (1, 1):
        steps = ((i - 1, j - 1), (i - 1, j), (i, j - 1))
        i, j = min(steps, key=lambda s: acc[s])  # min keeps the first of equal values: diagonal first
        path.append((i - 1, j - 1))
    return float(acc[-1, -1]), np.array(path[::-1], dtype=np.int64)


def dtw_distance(a: np.ndarray, b: np.ndarray, *, window: int | None = None) -> float:
    """DTW distance (sum of local Euclidean costs on the optimal path, input units); see :func:`dtw_path`.

    >>> dtw_distance(np.array([0.0, 1, 2]), np.array([0.0, 0, 1, 2]))
    0.0
    """
    x, y = _sequence(a, "a"), _sequence(b, "b")
    return float(_dtw_table(x, y, window)[0][-1, -1])


def normalised_dtw(a: np.ndarray, b: np.ndarray, *, window: int | None = None) -> float:
    """DTW distance divided by the length of its warping path: mean per-step cost, in the input's units."""
    dist, path = dtw_path(a, b, window=window)
    return dist / len(path)


def pose_curve_deviation(pred: np.ndarray, ref: np.ndarray, *, scale: float | None = None,
                         align: Literal["none", "dtw"] = "none", window: int | None = None) -> np.ndarray:
    """``(N_ref,)`` relative deviation of a tracked pose curve from the reference curve at each reference frame.

    ``pred (N, D)``, ``ref (N_ref, D)`` in the same units (e.g. joint angles in degrees, or flattened joint
    coordinates). Deviation = Euclidean distance / ``scale``; ``scale`` defaults to the reference's amplitude,
    the norm of its per-channel peak-to-peak range. ``align="none"`` compares frame t with frame t (needs
    N == N_ref); ``"dtw"`` first aligns with :func:`dtw_path` and takes, for each reference frame, the mean
    distance to the predicted frames the path pairs it with.
    """
    p, r = _sequence(pred, "pred"), _sequence(ref, "ref")
    if p.shape[1] != r.shape[1]:
        raise MetricError(f"expected pred and ref with the same channels D, got {p.shape[1]} and {r.shape[1]}")
    if scale is None:
        scale = float(np.linalg.norm(np.ptp(r, axis=0)))
        if scale == 0:
            raise MetricError("the reference curve is constant, so it has no amplitude to scale by; pass scale=")
    elif not (np.isfinite(scale) and scale > 0):
        raise MetricError(f"expected scale > 0, got {scale}")
    if align == "none":
        if len(p) != len(r):
            raise MetricError(f"align='none' needs curves of the same length, got {len(p)} and {len(r)}; "
                              f"use align='dtw'")
        return np.linalg.norm(p - r, axis=1) / scale
    if align != "dtw":
        raise MetricError(f"expected align 'none' or 'dtw', got {align!r}")
    _, path = dtw_path(r, p, window=window)
    d = np.linalg.norm(r[path[:, 0]] - p[path[:, 1]], axis=1)
    return np.bincount(path[:, 0], weights=d, minlength=len(r)) / np.bincount(path[:, 0], minlength=len(r)) / scale


def pose_curve_fit_rate(pred: np.ndarray, ref: np.ndarray, *, tol: float = 0.05, scale: float | None = None,
                        align: Literal["none", "dtw"] = "none", window: int | None = None) -> float:
    """Pose-curve fit rate of paper 000: fraction of reference frames whose deviation is ``<= tol``.

    Paper 000 (Figure 7) plots the tracked "action pose curve" against the actual one and reports a "recognition
    fit rate" above 94 % and deviations between methods of 3.17 % / 6.38 %, without a formula. Adopted here:
    the deviation of each reference frame is the distance between the curves relative to the reference's
    amplitude (:func:`pose_curve_deviation`), so it is a percentage like the paper's, and a frame *fits* when
    it deviates by at most ``tol`` (default 5 % of the amplitude, the size of the deviations the paper reports).
    The rate is the fraction of fitting frames, in [0, 1]. ``align="dtw"`` removes timing differences first
    (DTW is the paper's comparison baseline); ``"none"`` scores the curves as they are timed.

    >>> t = np.linspace(0, 1, 50)
    >>> pose_curve_fit_rate(np.sin(6 * t) + 0.01, np.sin(6 * t))
    1.0
    """
    if not (np.isfinite(tol) and tol >= 0):
        raise MetricError(f"expected tol >= 0, got {tol}")
    return float(np.mean(pose_curve_deviation(pred, ref, scale=scale, align=align, window=window) <= tol))


# ---------------------------------------------------------------------------------------------------------------
# Registry entries

ACTION_TRACKING_ACCURACY = Metric("action_tracking_accuracy", "higher", "fraction",
                                  "per-action fraction of GT joint-frames tracked correctly (paper 000)",
                                  action_tracking_accuracy)

POSE_CURVE_FIT_RATE = Metric("pose_curve_fit_rate", "higher", "fraction",
                             "fraction of frames within 5% of the reference pose curve's amplitude (paper 000)",
                             pose_curve_fit_rate)

DTW = Metric("dtw", "lower", "input units", "dynamic time warping distance between two pose sequences",
             dtw_distance, reference="classic DTW dynamic programme (Sakoe & Chiba 1978)")

NORMALISED_DTW = Metric("dtw_normalised", "lower", "input units per step",
                        "DTW distance divided by the warping-path length", normalised_dtw)
