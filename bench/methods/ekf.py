"""ekf: a constant-velocity Kalman filter per joint that fuses a real-time and a delayed stream.

State per joint and axis: position and velocity, ``x = [p, v]``; motion model ``p' = p + v dt`` with white-noise
acceleration of spectral density ``accel_psd`` (m²/s³); measurement ``z = p + noise``. With this linear model
the EKF's Jacobians are the model matrices themselves, so the filter below is the exact (E)KF; a nonlinear
model would plug its Jacobians into ``_predict`` / ``_update``.

Delayed measurements are handled by re-processing, which is exact for a linear filter: a *lagged* filter sits
at the time of the newest full-body frame that has arrived and has fused every measurement up to then; at each
output frame it absorbs the newly arrived full-body frame, then a copy of it is propagated to the present
through the buffered real-time upper-body measurements. Joints the real-time stream does not see are thus
extrapolated by the motion model from their last delayed measurement.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from bench.methods.base import Method
from bench.methods.fusion_common import FusionInputs, fusion_inputs
from bench.core.errors import ConfigError
from bench.core.types import Episode, Prediction

__all__ = ["EKF", "EKFConfig", "KalmanFusion", "PolynomialMotionFilter", "ConstantVelocityFilter"]


@dataclass(frozen=True, slots=True)
class EKFConfig:
    """Noise model of the filter. Defaults describe the sensors, not any one dataset's numbers."""

    accel_psd: float = 4.0              # m²/s³, white-noise acceleration density (brisk limb motion)
    upper_std: float | None = None      # metres per axis, real-time stream; None: the stream's stated noise
    full_std: float | None = None       # metres per axis, delayed stream; None: the stream's stated noise
    init_vel_std: float = 1.0           # m/s, prior on a joint's velocity when it is first seen
    fallback_std: float = 0.03          # metres per axis, used when None is given and the stream states nothing

    def __post_init__(self) -> None:
        for name in ("accel_psd", "upper_std", "full_std", "init_vel_std", "fallback_std"):
            value = getattr(self, name)
            if value is None and name in ("upper_std", "full_std"):
                continue
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"EKFConfig.{name} must be a positive number, got {value!r}")


class PolynomialMotionFilter:
    """Vectorised Kalman filter over J joints x 3 axes with a polynomial motion model of ``order``.

    ``order`` 1 is constant velocity (state [p, v], white-noise acceleration of density ``psd`` m²/s³), 2 is
    constant acceleration ([p, v, a], white-noise jerk, m²/s⁵). The covariance is shared by a joint's axes.
    """

    def __init__(self, num_joints: int, dt: float, *, order: int, psd: float, init_stds: tuple[float, ...]):
        from math import factorial

        n = order + 1
        if len(init_stds) != order:
            raise ConfigError(f"expected {order} prior standard deviations (velocity{', acceleration' * (order > 1)}), "
                              f"got {init_stds}")
        self.dt, self.init_stds = dt, tuple(init_stds)
        self.x = np.zeros((num_joints, 3, n))                   # (J, 3, [p, v, (a)]) SI units
        self.P = np.zeros((num_joints, n, n))                   # (J, n, n)
        self.seen = np.zeros(num_joints, dtype=bool)
        self.F = np.array([[dt ** (j - i) / factorial(j - i) if j >= i else 0.0 for j in range(n)] for i in range(n)])
        # discretised white noise on the highest derivative: q dt^(2m+1-i-j) / ((m-i)! (m-j)! (2m+1-i-j))
        m = order
        self.Q = psd * np.array([[dt ** (2 * m + 1 - i - j) / (factorial(m - i) * factorial(m - j) * (2 * m + 1 - i - j))
                                  for j in range(n)] for i in range(n)])

    def copy(self) -> "PolynomialMotionFilter":
        new = object.__new__(PolynomialMotionFilter)
        new.dt, new.init_stds, new.F, new.Q = self.dt, self.init_stds, self.F, self.Q
        new.x, new.P, new.seen = self.x.copy(), self.P.copy(), self.seen.copy()
        return new

    def predict(self) -> None:
        self.x = self.x @ self.F.T
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, joints: np.ndarray, z: np.ndarray, std: float) -> None:
        """Fuse measurements ``z (Js, 3)`` of joints ``joints (Js,)``; NaN rows (dropouts) are skipped."""
        ok = np.isfinite(z).all(axis=1)
        joints, z = joints[ok], z[ok]
        if joints.size == 0:
            return
        fresh = ~self.seen[joints]
        if fresh.any():  # first sight: start at the measurement, the derivatives unknown
            jf = joints[fresh]
            self.x[jf] = 0.0
            self.x[jf, :, 0] = z[fresh]
            self.P[jf] = np.diag([std**2, *(s**2 for s in self.init_stds)])
            self.seen[jf] = True
        js, zs = joints[~fresh], z[~fresh]
        if js.size == 0:
            return
        P = self.P[js]                                         # (Js, n, n)
        S = P[:, 0, 0] + std**2                                # (Js,)
        K = P[:, :, 0] / S[:, None]                            # (Js, n)
        innov = zs - self.x[js, :, 0]                          # (Js, 3)
        self.x[js] += innov[:, :, None] * K[:, None, :]
        self.P[js] = P - K[:, :, None] * P[:, 0, :][:, None, :]

    def positions(self) -> np.ndarray:
        pos = self.x[..., 0].copy()                            # (J, 3)
        pos[~self.seen] = np.nan
        return pos


def ConstantVelocityFilter(num_joints: int, dt: float, cfg: EKFConfig) -> PolynomialMotionFilter:
    """The constant-velocity filter of :class:`EKF` (kept as a name for readers and tests)."""
    return PolynomialMotionFilter(num_joints, dt, order=1, psd=cfg.accel_psd, init_stds=(cfg.init_vel_std,))


def _noise(configured: float | None, stated: float, fallback: float) -> float:
    if configured is not None:
        return configured
    return stated if np.isfinite(stated) and stated > 0 else fallback


class _OnlineFusion:
    """The causal loop of the Kalman fusion methods: one :meth:`step` per output frame."""

    def __init__(self, inp: FusionInputs, cfg, make_filter: Callable[[int, float], PolynomialMotionFilter]):
        self.inp, self.cfg = inp, cfg
        self.upper_std = _noise(cfg.upper_std, inp.upper_std, cfg.fallback_std)
        self.full_std = _noise(cfg.full_std, inp.full_std, cfg.fallback_std)
        self.all_joints = np.arange(inp.full.shape[1])
        self.lagged = make_filter(inp.full.shape[1], 1.0 / inp.fps)
        self.lag_frame = -1                                    # frame the lagged filter has reached

    def _absorb(self, filt: PolynomialMotionFilter, frame: int, with_full: bool) -> None:
        if frame > 0 and filt.seen.any():
            filt.predict()
        filt.update(self.inp.upper_index, self.inp.upper[frame], self.upper_std)
        if with_full:
            filt.update(self.all_joints, self.inp.full[frame], self.full_std)

    def step(self, k: int) -> np.ndarray:
        """Pose at frame ``k`` (J, 3) from upper[:k+1] and full[:k-D+1]. Frames must come in order."""
        newest_full = k - self.inp.delay_frames
        while self.lag_frame < newest_full:
            self.lag_frame += 1
            self._absorb(self.lagged, self.lag_frame, with_full=True)
        current = self.lagged.copy()
        for frame in range(max(self.lag_frame + 1, 0), k + 1):
            self._absorb(current, frame, with_full=False)
        return current.positions()


class KalmanFusion(Method):
    """Shared body of the Kalman fusion methods; subclasses say which motion model (``_make_filter``)."""

    tasks = ("fusion",)

    def _make_filter(self, num_joints: int, dt: float) -> PolynomialMotionFilter:
        raise NotImplementedError

    def _loop(self, inp: FusionInputs) -> _OnlineFusion:
        return _OnlineFusion(inp, self.config, self._make_filter)

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        out = []
        for ep in episodes:
            loop = self._loop(fusion_inputs(ep))
            pred = np.stack([loop.step(k) for k in range(ep.num_frames)])    # (T, J, 3)
            out.append(Prediction(episode_id=ep.id, joints3d=pred))
        return out

    def latency_step(self, episode: Episode):
        """One real-time step in steady state: absorb the newly arrived delayed frame, propagate to now."""
        inp = fusion_inputs(episode)
        loop = self._loop(inp)
        k0 = min(inp.num_frames - 2, max(inp.delay_frames + 30, 0))
        for k in range(k0):
            loop.step(k)
        snapshot = (loop.lagged.copy(), loop.lag_frame)

        def step() -> None:
            loop.lagged, loop.lag_frame = snapshot[0].copy(), snapshot[1]
            loop.step(k0)

        return step


class EKF(KalmanFusion):
    """Constant-velocity Kalman filter per joint fusing the real-time upper body and the delayed full body."""

    name = "ekf"
    version = "1"
    Config = EKFConfig

    def _make_filter(self, num_joints: int, dt: float) -> PolynomialMotionFilter:
        return ConstantVelocityFilter(num_joints, dt, self.config)
