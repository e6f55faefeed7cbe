"""ekf-ca: the fusion Kalman filter of :mod:`bench.methods.ekf` with a constant-acceleration motion model.

State per joint and axis: position, velocity and acceleration, ``x = [p, v, a]``; motion model
``p' = p + v dt + a dt²/2``, ``v' = v + a dt``, driven by white-noise jerk of spectral density ``jerk_psd``
(m²/s⁵), whose discretised covariance is ``q [[dt⁵/20, dt⁴/8, dt³/6], [dt⁴/8, dt³/3, dt²/2], [dt³/6, dt²/2, dt]]``;
measurement ``z = p + noise``. The model is linear, so this (E)KF is exact.

Delayed measurements are handled exactly as ``ekf`` does, by re-processing: the lagged filter absorbs each
newly arrived full-body frame, and a copy is propagated to the present through the buffered real-time
measurements. The loop, the filter and the method body are ``ekf``'s (``KalmanFusion``, ``PolynomialMotionFilter``
of order 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.methods.ekf import KalmanFusion, PolynomialMotionFilter
from bench.core.errors import ConfigError

__all__ = ["EKFCA", "EKFCAConfig", "ConstantAccelerationFilter"]


@dataclass(frozen=True, slots=True)
class EKFCAConfig:
    """Noise model. Defaults describe brisk limb motion and the sensors, not any one dataset's numbers."""

    jerk_psd: float = 100.0             # m²/s⁵: accelerations of ~5 m/s² change within ~0.25 s
    upper_std: float | None = None      # metres per axis, real-time stream; None: the stream's stated noise
    full_std: float | None = None       # metres per axis, delayed stream; None: the stream's stated noise
    init_vel_std: float = 1.0           # m/s, prior on a joint's velocity when it is first seen
    init_acc_std: float = 10.0          # m/s², prior on its acceleration
    fallback_std: float = 0.03          # metres per axis, used when None is given and the stream states nothing

    def __post_init__(self) -> None:
        for name in ("jerk_psd", "upper_std", "full_std", "init_vel_std", "init_acc_std", "fallback_std"):
            value = getattr(self, name)
            if value is None and name in ("upper_std", "full_std"):
                continue
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"EKFCAConfig.{name} must be a positive number, got {value!r}")


def ConstantAccelerationFilter(num_joints: int, dt: float, cfg: EKFCAConfig) -> PolynomialMotionFilter:
    """The constant-acceleration filter: ``ekf``'s polynomial filter of order 2 driven by white-noise jerk."""
    return PolynomialMotionFilter(num_joints, dt, order=2, psd=cfg.jerk_psd,
                                  init_stds=(cfg.init_vel_std, cfg.init_acc_std))


class EKFCA(KalmanFusion):
    """Constant-acceleration Kalman filter per joint fusing the real-time upper body and the delayed full body."""

    name = "ekf-ca"
    version = "1"
    Config = EKFCAConfig

    def _make_filter(self, num_joints: int, dt: float) -> PolynomialMotionFilter:
        return ConstantAccelerationFilter(num_joints, dt, self.config)
