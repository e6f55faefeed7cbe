"""3D pose errors, after facebookresearch/VideoPose3D ``common/loss.py`` (see reference metrics.md b.3).

All positions in metres. ``N`` samples (frames), ``J`` joints.
"""

from __future__ import annotations

import numpy as np

from bench.errors import MetricError
from bench.metrics.base import Metric, as_float_array, check_same_shape

__all__ = ["mpjpe", "per_joint_errors", "MPJPE"]


def per_joint_errors(pred: np.ndarray, target: np.ndarray, *, root: int | None = None) -> np.ndarray:
    """Euclidean error of every joint, ``(N, J)`` metres, from ``pred`` and ``target`` of shape ``(N, J, 3)``.

    ``root``: when given, both poses are made relative to that joint first (VideoPose3D "Protocol #1" zeroes
    the root of the target, so the root's error of 0 stays in the mean). Non-finite inputs raise MetricError:
    an MPJPE has no notion of a miss, so a NaN prediction is a method bug to report, not a number to average.
    """
    p = as_float_array(pred, "pred")
    t = as_float_array(target, "target")
    check_same_shape(p, t, "(N, J, 3)")
    if p.ndim != 3 or p.shape[-1] != 3:
        raise MetricError(f"expected poses of shape (N, J, 3), got {p.shape}")
    if not np.isfinite(t).all():
        raise MetricError(f"targets contain {int((~np.isfinite(t)).sum())} non-finite values; mask them first")
    if not np.isfinite(p).all():
        bad = np.argwhere(~np.isfinite(p).all(axis=-1))
        raise MetricError(f"predictions contain non-finite values at {len(bad)} (frame, joint) places, "
                          f"first at frame {bad[0][0]}, joint {bad[0][1]}")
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
