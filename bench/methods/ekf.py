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
    Every step is a handful of whole-array operations for all joints at once: the covariance prediction
    ``F P Fᵀ`` is one product with ``F ⊗ F`` on the row-major flattened covariances, and a measurement of a
    contiguous run of joints (the usual case) is applied through a slice, not an index array. The covariance
    recursion does not depend on the measured values, and in steady state it settles into a fixed point or, by
    rounding, a short cycle of values (a few dozen on the shipped sets), so each covariance step (and its gains)
    is remembered by the bytes of the covariance it started from and looked up the next time: the same numbers,
    computed once. Remembered covariances are read-only arrays shared with the filter's copies; a step replaces
    ``P``, never writes into it.
    """

    _MEMO_SIZE = 512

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
        self._FT = np.ascontiguousarray(self.F.T)
        self._FFT = np.ascontiguousarray(np.kron(self.F, self.F).T)     # vec(F P Fᵀ) = (F ⊗ F) vec(P), row-major
        self._Qv = self.Q.ravel()
        self._memo: dict[tuple, object] = {}                   # covariance steps, shared with copies

    def copy(self) -> "PolynomialMotionFilter":
        new = object.__new__(PolynomialMotionFilter)
        new.dt, new.init_stds, new.F, new.Q = self.dt, self.init_stds, self.F, self.Q
        new._FT, new._FFT, new._Qv, new._memo = self._FT, self._FFT, self._Qv, self._memo
        new.x, new.P, new.seen = self.x.copy(), self.P, self.seen.copy()   # P is replaced, never written into
        return new

    def _remember(self, key: tuple, value):
        if len(self._memo) >= self._MEMO_SIZE:
            self._memo.clear()
        self._memo[key] = value
        return value

    def predict(self) -> None:
        self.x = self.x @ self._FT
        self.predict_covariance()

    def predict_covariance(self) -> None:
        """The covariance half of :meth:`predict`: ``P = F P Fᵀ + Q``."""
        key = ("predict", self.P.tobytes())
        P = self._memo.get(key)
        if P is None:
            j, n = self.P.shape[:2]
            P = (self.P.reshape(j, n * n) @ self._FFT + self._Qv).reshape(j, n, n)
            P.setflags(write=False)
            self._remember(key, P)
        self.P = P

    def update(self, joints: np.ndarray | slice, z: np.ndarray, std: float) -> None:
        """Fuse measurements ``z (Js, 3)`` of joints ``joints`` (an index array, or a slice); NaN rows (dropouts)
        are skipped."""
        if isinstance(joints, slice):
            if np.isfinite(z).all() and self.seen[joints].all():     # the steady state: no dropout, all seen
                self._correct(joints, z, std)
                return
            joints = np.arange(self.seen.shape[0])[joints]
        ok = np.isfinite(z).all(axis=1)
        joints, z = joints[ok], z[ok]
        if joints.size == 0:
            return
        fresh = ~self.seen[joints]
        if fresh.any():  # first sight: start at the measurement, the derivatives unknown
            jf = joints[fresh]
            self.x[jf] = 0.0
            self.x[jf, :, 0] = z[fresh]
            P = self.P.copy()
            P[jf] = np.diag([std**2, *(s**2 for s in self.init_stds)])
            self.P = P
            self.seen[jf] = True
        js, zs = joints[~fresh], z[~fresh]
        if js.size:
            self._correct(js, zs, std)

    def correct_covariance(self, js: np.ndarray | slice, std: float) -> np.ndarray:
        """The covariance half of a measurement of joints ``js`` (all seen) with noise ``std``: ``P`` updated;
        returns the Kalman gains ``(Js, n)``, which depend on the covariance only."""
        which = (js.start, js.stop) if isinstance(js, slice) else js.tobytes()
        key = ("correct", which, std, self.P.tobytes())
        found = self._memo.get(key)
        if found is None:
            P = self.P[js]                                     # (Js, n, n)
            col = P[:, :, 0]                                   # (Js, n)
            K = col / (col[:, :1] + std**2)                    # (Js, n) Kalman gains, S = P00 + r
            new = self.P.copy()
            new[js] = P - K[:, :, None] * P[:, :1, :]
            new.setflags(write=False)
            found = self._remember(key, (K, new))
        K, self.P = found
        return K

    def _correct(self, js: np.ndarray | slice, zs: np.ndarray, std: float) -> None:
        K = self.correct_covariance(js, std)
        innov = zs - self.x[js, :, 0]                          # (Js, 3)
        self.x[js] += innov[:, :, None] * K[:, None, :]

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


def _as_slice(index: np.ndarray) -> np.ndarray | slice:
    """A contiguous ascending index array as the equal slice (cheaper to apply); any other index as it is."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


class _OnlineFusion:
    """The causal loop of the Kalman fusion methods: one :meth:`step` per output frame.

    Propagating the lagged filter to the present through the buffered real-time measurements is linear in the
    lagged state and in those measurements, with coefficients that depend only on the lagged covariance and on
    how many frames are buffered. In steady state (every joint seen, no dropout in the buffer) the covariance of
    the lagged filter settles into a fixed point or a short cycle, so the coefficients are computed once per
    covariance and reused:
    the present pose is then two small products, instead of re-running the filter through every buffered frame.
    Other frames (start-up, dropouts) re-run the filter as it is written in :meth:`_propagate_by_filter`. The
    two agree to rounding (tests/test_fusion.py checks 1e-9 m on whole episodes).
    """

    _MAX_MAPS = 256                                            # covariances remembered (a steady cycle: ~50)

    def __init__(self, inp: FusionInputs, cfg, make_filter: Callable[[int, float], PolynomialMotionFilter], *,
                 reprocess: bool = False):
        self.inp, self.cfg, self.reprocess = inp, cfg, reprocess
        self.upper_std = _noise(cfg.upper_std, inp.upper_std, cfg.fallback_std)
        self.full_std = _noise(cfg.full_std, inp.full_std, cfg.fallback_std)
        self.all_joints = slice(0, inp.full.shape[1])
        self.upper_index = _as_slice(np.asarray(inp.upper_index))
        self.lagged = make_filter(inp.full.shape[1], 1.0 / inp.fps)
        self.lag_frame = -1                                    # frame the lagged filter has reached
        self._maps: dict[tuple[bytes, int], tuple[np.ndarray, np.ndarray]] = {}
        self.map_hits = self.map_misses = 0

    def _absorb(self, filt: PolynomialMotionFilter, frame: int, with_full: bool) -> None:
        if frame > 0 and filt.seen.any():
            filt.predict()
        filt.update(self.upper_index, self.inp.upper[frame], self.upper_std)
        if with_full:
            filt.update(self.all_joints, self.inp.full[frame], self.full_std)

    def _propagate_by_filter(self, first: int, k: int) -> np.ndarray:
        current = self.lagged.copy()
        for frame in range(first, k + 1):
            self._absorb(current, frame, with_full=False)
        return current.positions()

    def _map(self, frames: int) -> tuple[np.ndarray, np.ndarray]:
        """(a (J, n), b (Ju, frames)): the present position of joint j on axis c is
        ``a[j] · x_lag[j, c] + Σ_i b[j, i] z_i[j, c]`` (b for the real-time joints only)."""
        key = (self.lagged.P.tobytes(), frames)
        found = self._maps.get(key)
        if found is not None:
            self.map_hits += 1
            return found
        self.map_misses += 1
        f = self.lagged.copy()                                 # the filter's own covariance steps and gains,
        f._memo = {}                                           # remembered apart from the running filter's
        j, n = f.P.shape[:2]
        up = self.upper_index
        M = np.broadcast_to(np.eye(n), (j, n, n)).copy()      # x_now = M x_lag + Σ_i N_i z_i, per joint
        N = np.zeros((M[up].shape[0], frames, n))
        for i in range(frames):
            f.predict_covariance()
            M = f.F @ M
            N = N @ f._FT
            K = f.correct_covariance(up, self.upper_std)      # (Ju, n)
            M[up] -= K[:, :, None] * M[up, :1, :]
            N -= K[:, None, :] * N[:, :, :1]
            N[:, i] += K
        found = (np.ascontiguousarray(M[:, 0, :]), np.ascontiguousarray(N[:, :, 0]))
        if len(self._maps) >= self._MAX_MAPS:
            self._maps.clear()
        self._maps[key] = found
        return found

    def step(self, k: int) -> np.ndarray:
        """Pose at frame ``k`` (J, 3) from upper[:k+1] and full[:k-D+1]. Frames must come in order."""
        newest_full = k - self.inp.delay_frames
        while self.lag_frame < newest_full:
            self.lag_frame += 1
            self._absorb(self.lagged, self.lag_frame, with_full=True)
        first = max(self.lag_frame + 1, 0)
        buffered = self.inp.upper[first:k + 1]                 # (frames, Ju, 3)
        if self.reprocess or first == 0 or not self.lagged.seen.all() or not np.isfinite(buffered).all():
            return self._propagate_by_filter(first, k)
        a, b = self._map(k + 1 - first)
        pos = np.einsum("jn,jcn->jc", a, self.lagged.x)         # (J, 3)
        pos[self.upper_index] += np.einsum("ui,iuc->uc", b, buffered)
        return pos


class KalmanFusion(Method):
    """Shared body of the Kalman fusion methods; subclasses say which motion model (``_make_filter``)."""

    tasks = ("fusion",)
    # True: re-run the filter through the buffered frames at every step instead of the closed form (the same
    # poses to rounding; the reference the closed form is tested and timed against)
    reprocess = False

    def _make_filter(self, num_joints: int, dt: float) -> PolynomialMotionFilter:
        raise NotImplementedError

    def _loop(self, inp: FusionInputs) -> _OnlineFusion:
        return _OnlineFusion(inp, self.config, self._make_filter, reprocess=self.reprocess)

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

        def step() -> np.ndarray:
            loop.lagged, loop.lag_frame = snapshot[0].copy(), snapshot[1]
            return loop.step(k0)

        return step


class EKF(KalmanFusion):
    """Constant-velocity Kalman filter per joint fusing the real-time upper body and the delayed full body."""

    name = "ekf"
    version = "1"
    Config = EKFConfig

    def _make_filter(self, num_joints: int, dt: float) -> PolynomialMotionFilter:
        return ConstantVelocityFilter(num_joints, dt, self.config)
