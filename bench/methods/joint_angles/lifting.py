"""3D part locations from 2D part beliefs and a depth image (paper 002, section 3.5).

"For each part, we choose the location to be the point with the maximum belief. If the maximum belief for a part
is below a threshold ε, we conclude that this part is either occluded or truncated." The part beliefs (the
per-pixel maps of a Convolutional Pose Machine, section 3.4) are moved onto the point cloud that the depth image
and the Kinect intrinsics define; here that is the pinhole back-projection of the maximum-belief pixel. Kinect
depth is sparse near the sensor (section 3.3): where the pixel has no depth, the median of the valid depths in a
``(2r+1)²`` neighbourhood stands in (a choice made here; the paper does not say), and with none the part is lost.
The world transform of the registered point clouds is left to the caller: angles do not depend on it.
"""

from __future__ import annotations

import numpy as np

from bench.core.errors import MethodError

__all__ = ["parts_to_3d"]


def parts_to_3d(beliefs: np.ndarray, depth: np.ndarray, K: np.ndarray, *, epsilon: float | None = None,
                radius: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``(joints (T, J, 3) metres in the camera frame, confidence (T, J))`` from part beliefs and depth.

    beliefs: (T, J, H, W) per-pixel part beliefs; depth: (T, H, W) metres (0 or NaN where the sensor has none);
    K: (3, 3) intrinsics of the depth-registered image. The confidence is the maximum belief; a part whose
    maximum is below ``epsilon`` (when given) or that has no depth nearby is NaN with confidence 0.

    >>> b = np.zeros((1, 1, 3, 4)); b[0, 0, 1, 2] = 0.8
    >>> j, c = parts_to_3d(b, np.full((1, 3, 4), 2.0), np.array([[2.0, 0, 2], [0, 2.0, 1], [0, 0, 1]]))
    >>> j.tolist(), c.tolist()
    ([[[0.0, 0.0, 2.0]]], [[0.8]])
    """
    b = np.asarray(beliefs, dtype=np.float64)
    d = np.asarray(depth, dtype=np.float64)
    if b.ndim != 4 or d.shape != (b.shape[0], *b.shape[2:]):
        raise MethodError(f"expected beliefs (T, J, H, W) and depth (T, H, W) of the same T, H, W, got {b.shape} "
                          f"and {d.shape}")
    if np.asarray(K).shape != (3, 3):
        raise MethodError(f"expected 3x3 intrinsics, got shape {np.asarray(K).shape}")
    T, J, H, W = b.shape
    flat = b.reshape(T, J, H * W)
    arg = np.nanargmax(np.where(np.isfinite(flat), flat, -np.inf), axis=2)     # (T, J)
    conf = np.take_along_axis(flat, arg[..., None], axis=2)[..., 0]
    v, u = np.divmod(arg, W)                                                   # rows, columns
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan)
    z = np.full((T, J), np.nan)
    for t in range(T):
        for j in range(J):
            z0 = d[t, v[t, j], u[t, j]]
            if np.isnan(z0):                                                   # a depth hole: look around
                patch = d[t, max(v[t, j] - radius, 0): v[t, j] + radius + 1,
                          max(u[t, j] - radius, 0): u[t, j] + radius + 1]
                z0 = np.nanmedian(patch) if np.isfinite(patch).any() else np.nan
            z[t, j] = z0
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    joints = np.stack([(u - cx) * z / fx, (v - cy) * z / fy, z], axis=-1)
    lost = ~np.isfinite(z) | ~np.isfinite(conf)
    if epsilon is not None:
        lost |= conf < epsilon
    joints[lost] = np.nan
    conf = np.where(lost, 0.0, np.clip(conf, 0.0, 1.0))
    return joints, conf
