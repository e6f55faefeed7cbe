"""Time alignment of two recordings of one performance by cross-correlating their variation functions.

Paper 002, section 3.1 ("Data Alignment"): the RGB-D frames and the MoCap trajectories come from two systems
that start at different times and run at different rates. Each recording is reduced to a *variation
function*, how much the data changes over time, and the delay between the two is found by exhaustively
sampling it and keeping the one at which the variation functions are most correlated (the paper writes
"minimize the cross-correlation"; the alignment it shows in Fig. 3 is the correlation's maximum, which is what
is computed here). The variable frame rate of the Kinect is first fixed by nearest-neighbour resampling to a
constant rate (the paper uses 10 fps): :func:`resample_nearest`.

- Eq. (1), trajectories: ``f_x(t) = ‖b(t)‖₂²`` with ``b(t)`` the body centre (pelvis): :func:`trajectory_variation`.
- Eq. (2), images: ``f_y(t) = ‖I_t^hog − I_0^hog‖₂²``, the squared distance of frame ``t``'s HOG vector to the
  first frame's: :func:`feature_variation` (any per-frame feature vector works; HOG is the paper's choice).

Sign convention of the offset: ``align_offset(x, y)`` returns ``d`` such that ``y[t + d]`` corresponds to
``x[t]``, i.e. ``y`` lags ``x`` by ``d`` frames (``y[t] = x[t - d]`` gives ``d``). Shapes: ``T`` frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.core.errors import MetricError
from bench.core.arrays import as_float_array

__all__ = ["AlignmentResult", "align_offset", "feature_variation", "resample_nearest", "trajectory_variation"]


def trajectory_variation(centre: np.ndarray) -> np.ndarray:
    """Eq. (1): ``‖b(t)‖²`` from body-centre positions ``centre (T, 3)`` (metres); NaN rows stay NaN.

    >>> trajectory_variation(np.array([[1.0, 2.0, 2.0], [0.0, 0.0, 0.5]]))
    array([9.  , 0.25])
    """
    b = as_float_array(centre, "centre")
    if b.ndim != 2:
        raise MetricError(f"expected body-centre positions of shape (T, D), got {b.shape}")
    return (b * b).sum(axis=1)


def feature_variation(features: np.ndarray) -> np.ndarray:
    """Eq. (2): ``‖F_t − F_0‖²`` from per-frame feature vectors ``features (T, D)`` (HOG in the paper).

    >>> feature_variation(np.array([[1.0, 1.0], [1.0, 3.0], [4.0, 5.0]]))
    array([ 0.,  4., 25.])
    """
    f = as_float_array(features, "features")
    if f.ndim != 2 or f.shape[0] == 0:
        raise MetricError(f"expected per-frame features of shape (T, D) with T >= 1, got {f.shape}")
    d = f - f[0]
    return (d * d).sum(axis=1)


def resample_nearest(timestamps: np.ndarray, values: np.ndarray, fps: float,
                     start: float | None = None, end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-neighbour resampling of a variable-rate signal to ``fps`` (the paper's fix for the ROS-Kinect rate).

    timestamps: (N,) seconds, non-decreasing; values: (N, ...) samples. Returns ``(times (M,), values (M, ...))``
    on the grid ``start, start + 1/fps, ...`` up to ``end`` (defaults: the first and last timestamp).

    >>> resample_nearest(np.array([0.0, 0.12, 0.31]), np.array([1.0, 2.0, 3.0]), 10.0)[1]
    array([1., 2., 2., 3.])
    """
    t = as_float_array(timestamps, "timestamps")
    v = np.asarray(values)
    if t.ndim != 1 or t.shape[0] == 0 or v.shape[:1] != t.shape:
        raise MetricError(f"expected timestamps (N,) with N >= 1 and values (N, ...), got {t.shape} and {v.shape}")
    if not np.isfinite(t).all() or (np.diff(t) < 0).any():
        raise MetricError("timestamps must be finite and non-decreasing")
    if not (np.isfinite(fps) and fps > 0):
        raise MetricError(f"expected fps > 0, got {fps}")
    t0 = t[0] if start is None else float(start)
    t1 = t[-1] if end is None else float(end)
    grid = t0 + np.arange(int(np.floor((t1 - t0) * fps + 1e-9)) + 1) / fps
    right = np.clip(np.searchsorted(t, grid), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(grid), dtype=int)
    left = np.maximum(right - 1, 0)
    nearest = np.where(np.abs(grid - t[left]) <= np.abs(t[right] - grid), left, right)
    return grid, v[nearest]


@dataclass(frozen=True, slots=True)
class AlignmentResult:
    """The delay that best aligns two variation functions, and the correlation at every delay tried."""

    offset_frames: int            # y lags x by this many frames: y[t + offset] ~ x[t]
    offset_seconds: float | None  # offset_frames / fps, None without fps
    correlation: float            # Pearson correlation over the overlap at the chosen offset, in [-1, 1]
    lags: np.ndarray              # (L,) int, every delay tried
    scores: np.ndarray            # (L,) correlation at each delay, NaN where the overlap was too short


def align_offset(x: np.ndarray, y: np.ndarray, *, fps: float | None = None, max_lag: int | None = None,
                 min_overlap: float = 0.5) -> AlignmentResult:
    """Exhaustive search for the delay between variation functions ``x (Tx,)`` and ``y (Ty,)`` (same rate).

    Each delay ``d`` in ``[-max_lag, max_lag]`` (default: every delay leaving ``min_overlap`` of the shorter
    signal in common) is scored by the Pearson correlation of ``x[t]`` and ``y[t + d]`` over their overlap,
    NaN samples left out; the overlap must hold at least ``min_overlap`` of the shorter signal, so that a
    short chance overlap cannot win. Normalising per overlap makes the score independent of the two signals'
    units (metres² against HOG distance). Ties go to the smallest ``|d|``.

    >>> x = np.sin(np.linspace(0, 6, 80)) + np.linspace(0, 1, 80)
    >>> align_offset(x, np.r_[np.zeros(7), x]).offset_frames
    7
    """
    a, b = as_float_array(x, "x"), as_float_array(y, "y")
    if a.ndim != 1 or b.ndim != 1 or a.size < 2 or b.size < 2:
        raise MetricError(f"expected two 1-D variation functions with at least 2 samples, got {a.shape} and {b.shape}")
    if not 0 < min_overlap <= 1:
        raise MetricError(f"min_overlap must be in (0, 1], got {min_overlap}")
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise MetricError(f"expected fps > 0, got {fps}")
    need = max(2, int(np.ceil(min_overlap * min(a.size, b.size))))
    lo, hi = -(a.size - need), b.size - need        # beyond these the overlap is shorter than `need`
    if max_lag is not None:
        if max_lag < 0:
            raise MetricError(f"max_lag must be >= 0, got {max_lag}")
        lo, hi = max(lo, -max_lag), min(hi, max_lag)
    if lo > hi:
        raise MetricError(f"no delay within max_lag={max_lag} leaves an overlap of {need} samples")
    lags = np.arange(lo, hi + 1)
    scores = np.full(lags.shape, np.nan)
    for k, d in enumerate(lags):
        s = max(0, -d)                               # first index of x in the overlap
        n = min(a.size - s, b.size - (s + d))
        xa, yb = a[s : s + n], b[s + d : s + d + n]
        ok = np.isfinite(xa) & np.isfinite(yb)
        if ok.sum() < need:
            continue
        xa, yb = xa[ok] - xa[ok].mean(), yb[ok] - yb[ok].mean()
        den = np.sqrt((xa * xa).sum() * (yb * yb).sum())
        if den > 0:
            scores[k] = (xa * yb).sum() / den
    if not np.isfinite(scores).any():
        raise MetricError("no delay gave a defined correlation (constant or all-NaN variation functions)")
    best = np.nanmax(scores)
    ties = lags[np.isclose(scores, best, rtol=0.0, atol=1e-12)]
    d = int(ties[np.argmin(np.abs(ties))])
    return AlignmentResult(offset_frames=d, offset_seconds=None if fps is None else d / fps,
                           correlation=float(best), lags=lags, scores=scores)
