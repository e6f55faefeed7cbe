"""3D pose errors, after facebookresearch/VideoPose3D ``common/loss.py`` (see reference metrics.md b.3).

All positions in metres. ``N`` samples (frames), ``J`` joints.
"""

from __future__ import annotations

import numpy as np

from bench.core.errors import MetricError
from bench.core.arrays import as_float_array
from bench.metrics.base import Metric, check_same_shape

__all__ = ["mpjpe", "per_joint_errors", "MPJPE", "similarity_transform", "procrustes_align", "scale_align", "pa_mpjpe",
           "n_mpjpe", "mpjve", "per_category_means", "PA_MPJPE", "N_MPJPE", "MPJVE"]


def _poses(pred: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both inputs as finite float ``(N, J, 3)`` arrays, with the same messages as :func:`per_joint_errors`."""
    p = as_float_array(pred, "pred")
    t = as_float_array(target, "target")
    check_same_shape(p, t, "(N, J, 3)")
    if p.ndim != 3 or p.shape[-1] != 3:
        raise MetricError(f"expected poses of shape (N, J, 3), got {p.shape}")
    if p.shape[1] < 1:
        raise MetricError(f"expected at least one joint, got shape {p.shape}")
    if not np.isfinite(t).all():
        raise MetricError(f"targets contain {int((~np.isfinite(t)).sum())} non-finite values; mask them first")
    if not np.isfinite(p).all():
        bad = np.argwhere(~np.isfinite(p).all(axis=-1))
        raise MetricError(f"predictions contain non-finite values at {len(bad)} (frame, joint) places, "
                          f"first at frame {bad[0][0]}, joint {bad[0][1]}")
    return p, t


def per_joint_errors(pred: np.ndarray, target: np.ndarray, *, root: int | None = None) -> np.ndarray:
    """Euclidean error of every joint, ``(N, J)`` metres, from ``pred`` and ``target`` of shape ``(N, J, 3)``.

    ``root``: when given, both poses are made relative to that joint first (VideoPose3D "Protocol #1" zeroes
    the root of the target, so the root's error of 0 stays in the mean). Non-finite inputs raise MetricError:
    an MPJPE has no notion of a miss, so a NaN prediction is a method bug to report, not a number to average.
    """
    p, t = _poses(pred, target)
    if root is not None:
        p = p - p[:, root : root + 1]
        t = t - t[:, root : root + 1]
    return np.linalg.norm(p - t, axis=-1)


def mpjpe(pred: np.ndarray, target: np.ndarray, *, root: int | None = None) -> float:
    """Mean per-joint position error in metres over ``(N, J, 3)`` poses.

    >>> mpjpe(np.zeros((1, 2, 3)), np.array([[[0, 0, 1.0], [0, 0, 0]]]))
    0.5
    """
    return float(per_joint_errors(pred, target, root=root).mean())


MPJPE = Metric("mpjpe", "lower", "m", "mean per-joint position error", mpjpe,
               reference="VideoPose3D common/loss.py::mpjpe")


# ----------------------------------------------------------------------------------------------------------------
# Aligned errors (Protocol #2, N-MPJPE), velocity error and per-category means


def similarity_transform(pred: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-sample similarity ``(a (N,), R (N, 3, 3), t (N, 1, 3))`` with ``a · pred @ R + t ≈ target``.

    VideoPose3D ``p_mpjpe``: centre both sets, divide by their Frobenius norms, SVD of ``X0ᵀ Y0``; where
    ``det R = −1`` the last column of ``V`` and the last singular value are negated, so ``R`` is always a proper
    rotation (a mirrored prediction is *not* undone by a reflection); scale ``a = tr(S)·‖X0‖/‖Y0‖``;
    ``t = μX − a μY R``. Row-vector convention (points are rows, ``x @ R``).

    Degenerate samples, where VideoPose3D divides 0 by 0 and returns NaN: a prediction with all joints at one point
    gets ``a = 0`` (the best similarity maps it to the target centroid), a collapsed target likewise; ``R`` is
    then whatever the SVD of the zero matrix gives.
    """
    p, t = _poses(pred, target)
    mu_x = t.mean(axis=1, keepdims=True)
    mu_y = p.mean(axis=1, keepdims=True)
    x0 = t - mu_x
    y0 = p - mu_y
    norm_x = np.sqrt((x0 ** 2).sum(axis=(1, 2), keepdims=True))
    norm_y = np.sqrt((y0 ** 2).sum(axis=(1, 2), keepdims=True))
    # Dividing a zero spread by 1 instead of 0 gives the limits described above rather than NaN.
    x0 = x0 / np.where(norm_x > 0, norm_x, 1.0)
    y0 = y0 / np.where(norm_y > 0, norm_y, 1.0)
    h = np.matmul(x0.transpose(0, 2, 1), y0)
    u, s, vt = np.linalg.svd(h)
    v = vt.transpose(0, 2, 1)
    r = np.matmul(v, u.transpose(0, 2, 1))
    sign = np.sign(np.linalg.det(r))
    sign = np.where(sign == 0, 1.0, sign)  # det is ±1 for an orthogonal R; 0 only in degenerate rounding
    v[:, :, -1] *= sign[:, None]
    s[:, -1] *= sign
    r = np.matmul(v, u.transpose(0, 2, 1))
    tr = s.sum(axis=1)[:, None, None]
    a = np.where(norm_y > 0, tr * norm_x / np.where(norm_y > 0, norm_y, 1.0), 0.0)
    shift = mu_x - a * np.matmul(mu_y, r)
    return a[:, 0, 0], r, shift


def procrustes_align(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``pred (N, J, 3)`` after the per-sample similarity of :func:`similarity_transform`, metres.

    Feed the result to :func:`per_joint_errors` for per-joint PA errors (e.g. per-unit sums for a bootstrap).
    """
    a, r, shift = similarity_transform(pred, target)
    p = as_float_array(pred, "pred")
    return a[:, None, None] * np.matmul(p, r) + shift


def pa_mpjpe(pred: np.ndarray, target: np.ndarray) -> float:
    """PA-MPJPE ("Protocol #2"), metres: MPJPE after per-sample similarity Procrustes alignment.

    No root handling is needed: the alignment removes any translation. Non-finite inputs raise, as for MPJPE.

    >>> x = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 2, 0], [0, 0, 3]]])
    >>> rz = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])    # 90° about z
    >>> round(pa_mpjpe(2.5 * x @ rz + 7.0, x), 9), mpjpe(2.5 * x @ rz + 7.0, x) > 1
    (0.0, True)
    """
    aligned = procrustes_align(pred, target)
    return float(np.linalg.norm(aligned - as_float_array(target, "target"), axis=-1).mean())


def scale_align(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``s · pred`` with the per-sample least-squares scale ``s = mean_j⟨p̂, p⟩ / mean_j⟨p̂, p̂⟩`` (Rhodin et al.).

    No centring: pass root-relative poses, as VideoPose3D does. A prediction that is all zeros gets ``s = 0``.
    """
    p, t = _poses(pred, target)
    num = (t * p).sum(axis=-1).mean(axis=-1)
    den = (p * p).sum(axis=-1).mean(axis=-1)
    s = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return s[:, None, None] * p


def n_mpjpe(pred: np.ndarray, target: np.ndarray) -> float:
    """N-MPJPE, metres: MPJPE after the per-sample scale of :func:`scale_align` (VideoPose3D ``n_mpjpe``).

    >>> x = np.array([[[1.0, 0, 0], [0, 2, 0]]])
    >>> n_mpjpe(0.5 * x, x)
    0.0
    """
    return float(np.linalg.norm(scale_align(pred, target) - as_float_array(target, "target"), axis=-1).mean())


def mpjve(pred: np.ndarray, target: np.ndarray, *, fps: float | None = None) -> float:
    """Mean per-joint velocity error over a sequence ``(T, J, 3)`` metres (VideoPose3D ``mean_velocity_error``).

    First differences along time, then their mean Euclidean error: metres per frame, or metres per second when
    ``fps`` (frames per second of the sequence) is given. Needs ``T >= 2``. Score each sequence separately:
    differencing across a boundary between two sequences would invent a velocity.

    >>> t = np.zeros((3, 1, 3)); p = t.copy(); p[1, 0, 0] = 0.01
    >>> round(mpjve(p, t), 12), round(mpjve(p, t, fps=30.0), 9)
    (0.01, 0.3)
    """
    p, t = _poses(pred, target)
    if p.shape[0] < 2:
        raise MetricError(f"MPJVE needs at least 2 frames along axis 0, got shape {p.shape}")
    err = float(np.linalg.norm(np.diff(p, axis=0) - np.diff(t, axis=0), axis=-1).mean())
    if fps is None:
        return err
    if not (np.isfinite(fps) and fps > 0):
        raise MetricError(f"fps must be a positive number, got {fps!r}")
    return err * float(fps)


def per_category_means(errors: np.ndarray, keys: np.ndarray | list[object]) -> dict[str, float]:
    """Mean of ``errors`` per category: ``errors (N,)`` or ``(N, ...)`` (e.g. per-joint ``(N, J)``), ``keys (N,)``.

    Every element of a sample's errors counts once, so for ``(N, J)`` a category's value is its MPJPE over all its
    (frame, joint) pairs, as MMPose's ``MPJPE_<action>``. Keys are stringified; the dict is sorted by key so tables
    come out in a stable order.

    >>> per_category_means(np.array([1.0, 2.0, 4.0]), ["dance", "sport", "dance"])
    {'dance': 2.5, 'sport': 2.0}
    """
    e = as_float_array(errors, "errors")
    k = np.asarray(keys, dtype=object)
    if e.ndim < 1 or k.ndim != 1 or k.shape[0] != e.shape[0]:
        raise MetricError(f"expected one key per sample on axis 0, got errors {e.shape} and keys {k.shape}")
    if e.shape[0] == 0:
        raise MetricError("expected at least one sample, got 0")
    if not np.isfinite(e).all():
        raise MetricError(f"errors contain {int((~np.isfinite(e)).sum())} non-finite values")
    flat = e.reshape(e.shape[0], -1)
    names = np.array([str(x) for x in k])
    uniq, inv = np.unique(names, return_inverse=True)
    sums = np.bincount(inv, weights=flat.sum(axis=1), minlength=len(uniq))
    counts = np.bincount(inv, minlength=len(uniq)) * flat.shape[1]
    return {str(u): float(s / c) for u, s, c in zip(uniq, sums, counts)}


PA_MPJPE = Metric("pa_mpjpe", "lower", "m", "MPJPE after per-sample similarity Procrustes (rotation, no reflection)",
                  pa_mpjpe, reference="VideoPose3D common/loss.py::p_mpjpe")
N_MPJPE = Metric("n_mpjpe", "lower", "m", "MPJPE after per-sample least-squares scale", n_mpjpe,
                 reference="VideoPose3D common/loss.py::n_mpjpe")
MPJVE = Metric("mpjve", "lower", "m/frame", "mean per-joint velocity error (first differences); m/s with fps",
               mpjve, reference="VideoPose3D common/loss.py::mean_velocity_error")
