"""angles-ekf: Kalman smoothing of the raw hip and knee angle trajectories.

State per angle: angle and angular velocity, ``x = [θ, θ̇]`` (degrees, deg/s); motion model ``θ' = θ + θ̇ dt``
with white-noise angular acceleration of spectral density ``q`` (deg²/s³); measurement ``z = θ + noise`` with
standard deviation ``meas_std / c`` for an angle of confidence ``c`` (a part that is only inferred is trusted
less), and no measurement where ``c < min_confidence`` (the part is absent, paper 002 section 3.5). The model is
linear, so the EKF's Jacobians are the model matrices and the filter is the exact (E)KF, as in
:mod:`bench.methods.ekf`; a Rauch–Tung–Striebel backward pass turns it into a smoother over the recording
(the task is scored off-line), and :meth:`AnglesEKF.latency_step` times the causal filter step.

``fit`` estimates what the config leaves as None from the training fold: ``meas_std`` as the robust
(1.4826 x MAD) spread of raw-minus-true angles on fully confident frames, and ``q`` from the variance of the
true angles' second differences (``Var Δ²θ = (2/3) q dt³`` under this model). The output confidence is the raw
angles', so the detection rate equals ``angles-raw``'s.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.methods.base import Method, config_from_dict
from bench.methods.joint_angles.common import angle_prediction, raw_angles
from bench.core.errors import ConfigError, MethodError
from bench.core.types import Episode, Prediction

__all__ = ["AnglesEKF", "AnglesEKFConfig", "kalman_smooth"]

FALLBACK_ACCEL_PSD = 2000.0   # deg²/s³ when neither the config nor a training fold gives one (brisk sit-stand)
FALLBACK_MEAS_STD = 5.0       # degrees, likewise


@dataclass(frozen=True, slots=True)
class AnglesEKFConfig:
    """Noise model of the smoother; None values are estimated from the training fold by ``fit``."""

    accel_psd: float | None = None   # deg²/s³, white-noise angular acceleration density
    meas_std: float | None = None    # degrees, error of an angle whose three parts have confidence 1
    min_confidence: float = 0.2      # below it an angle is not measured (paper's ε = 0.2)
    init_std: float = 30.0           # degrees, prior spread of the first angle around the first measurement
    init_vel_std: float = 60.0       # deg/s, prior on the angular velocity
    smoother: bool = True            # RTS backward pass; False: the causal filter's estimates

    def __post_init__(self) -> None:
        for name in ("accel_psd", "meas_std", "init_std", "init_vel_std"):
            v = getattr(self, name)
            if v is None and name in ("accel_psd", "meas_std"):
                continue
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v > 0):
                raise ConfigError(f"AnglesEKFConfig.{name} must be a positive number, got {v!r}")
        if not (isinstance(self.min_confidence, (int, float)) and 0 <= self.min_confidence <= 1):
            raise ConfigError(f"AnglesEKFConfig.min_confidence must be in [0, 1], got {self.min_confidence!r}")

    @classmethod
    def full(cls) -> AnglesEKFConfig:
        return cls()


def _model(dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Q = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    return F, Q


def kalman_smooth(z: np.ndarray, std: np.ndarray, dt: float, q: float, *, init_std: float, init_vel_std: float,
                  smoother: bool = True) -> np.ndarray:
    """Constant-velocity Kalman filter (+ RTS smoother) of ``A`` independent angles.

    z: (T, A) degrees, measurements, NaN where missing; std: (T, A) degrees, their noise (inf where missing).
    Returns (T, A) degrees; NaN for an angle that is never measured.
    """
    T, A = z.shape
    F, Q = _model(dt, q)
    ok = np.isfinite(z) & np.isfinite(std)
    first = np.where(ok.any(0), np.nan_to_num(z)[ok.argmax(0), np.arange(A)], np.nan)
    x = np.zeros((A, 2))
    x[:, 0] = np.nan_to_num(first)
    P = np.broadcast_to(np.diag([init_std**2, init_vel_std**2]), (A, 2, 2)).copy()
    xf, Pf, xp, Pp = (np.empty((T, A, 2)), np.empty((T, A, 2, 2)), np.empty((T, A, 2)), np.empty((T, A, 2, 2)))
    for t in range(T):
        if t > 0:
            x = x @ F.T
            P = F @ P @ F.T + Q
        xp[t], Pp[t] = x, P
        m = ok[t]
        if m.any():
            S = P[m, 0, 0] + std[t, m] ** 2                                # (Am,)
            K = P[m, :, 0] / S[:, None]                                    # (Am, 2)
            x[m] = x[m] + K * (z[t, m] - x[m, 0])[:, None]
            P[m] = P[m] - K[:, :, None] * P[m, 0, :][:, None, :]
        xf[t], Pf[t] = x, P
    xs = xf.copy()
    if smoother:
        for t in range(T - 2, -1, -1):
            C = Pf[t] @ F.T @ np.linalg.inv(Pp[t + 1])                     # (A, 2, 2)
            xs[t] = xf[t] + np.einsum("aij,aj->ai", C, xs[t + 1] - xp[t + 1])
    out = xs[..., 0]
    out[:, ~np.isfinite(first)] = np.nan
    return out


class AnglesEKF(Method):
    """Kalman filter + RTS smoother on each raw angle trajectory, its noise fitted on the training fold."""

    name = "angles-ekf"
    version = "1"
    tasks = ("joint-angles",)
    Config = AnglesEKFConfig

    def __init__(self, config: AnglesEKFConfig | None = None, *, seed: int = 0):
        super().__init__(config, seed=seed)
        self.accel_psd = self.config.accel_psd or FALLBACK_ACCEL_PSD    # deg²/s³ in use
        self.meas_std = self.config.meas_std or FALLBACK_MEAS_STD       # degrees in use

    def fit(self, train: Sequence[Episode], task: str) -> None:
        c = self.config
        res, d2 = [], []
        for ep in train:
            if ep.angles is None:
                continue
            truth = np.asarray(ep.angles, dtype=np.float64)
            if c.meas_std is None and ep.joints3d is not None:
                ang, conf = raw_angles(ep)
                sel = (conf >= 1.0) & np.isfinite(ang) & np.isfinite(truth)
                res.append((ang - truth)[sel])
            if c.accel_psd is None and truth.shape[0] >= 3:
                dd = np.diff(truth, n=2, axis=0)                                # degrees
                d2.append((dd[np.isfinite(dd)], 1.0 / ep.fps))
        if res and np.concatenate(res).size:
            r = np.concatenate(res)
            self.meas_std = float(max(1.4826 * np.median(np.abs(r - np.median(r))), 1e-3))
        if d2:
            # Var(Δ²θ) = (2/3) q dt³ per episode; pool the q estimates weighted by the number of differences
            qs = [(v.var() / (2.0 / 3.0 * dt**3), v.size) for v, dt in d2 if v.size > 1]
            if qs:
                self.accel_psd = float(max(sum(q * n for q, n in qs) / sum(n for _, n in qs), 1e-6))

    def _std(self, ang: np.ndarray, conf: np.ndarray) -> np.ndarray:
        usable = np.isfinite(ang) & (conf >= self.config.min_confidence) & (conf > 0)
        with np.errstate(divide="ignore"):
            return np.where(usable, self.meas_std / np.where(usable, conf, 1.0), np.inf)

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        c = self.config
        out = []
        for ep in episodes:
            ang, conf = raw_angles(ep)
            std = self._std(ang, conf)
            sm = kalman_smooth(np.where(np.isfinite(std), ang, np.nan), std, 1.0 / ep.fps, self.accel_psd,
                               init_std=c.init_std, init_vel_std=c.init_vel_std, smoother=c.smoother)
            sm = np.clip(sm, 0.0, 180.0)
            out.append(angle_prediction(ep, sm, np.where(np.isfinite(sm), conf, 0.0)))
        return out

    def latency_step(self, episode: Episode):
        """One causal filter step at batch 1: the newest frame's angles, predict, update."""
        from dataclasses import replace

        tail = replace(episode, joints3d=episode.joints3d[-1:],
                       confidence=None if episode.confidence is None else episode.confidence[-1:])
        F, Q = _model(1.0 / episode.fps, self.accel_psd)
        ang0, _ = raw_angles(tail)
        A = ang0.shape[1]
        state = {"x": np.zeros((A, 2)), "P": np.broadcast_to(np.eye(2), (A, 2, 2)).copy()}

        def step() -> np.ndarray:
            ang, conf = raw_angles(tail)
            std = self._std(ang, conf)[0]
            x, P = state["x"] @ F.T, F @ state["P"] @ F.T + Q
            m = np.isfinite(std)
            S = P[m, 0, 0] + std[m] ** 2
            K = P[m, :, 0] / S[:, None]
            x[m] += K * (ang[0, m] - x[m, 0])[:, None]
            P[m] -= K[:, :, None] * P[m, 0, :][:, None, :]
            state["x"], state["P"] = x, P
            return x[:, 0]

        return step

    def save(self, path: Path) -> None:
        Path(path).write_text(json.dumps({"config": self.config_dict(), "accel_psd": self.accel_psd,
                                          "meas_std": self.meas_std}, sort_keys=True))

    def load(self, path: Path) -> None:
        from bench.core import safe_io

        blob = safe_io.read_json(path, error=safe_io.file_error(MethodError))
        try:
            self.config = config_from_dict(AnglesEKFConfig, blob["config"])
            self.accel_psd, self.meas_std = float(blob["accel_psd"]), float(blob["meas_std"])
        except (KeyError, TypeError, ValueError) as exc:
            raise MethodError(f"{path}: expected an angles-ekf checkpoint with config, accel_psd and meas_std "
                              f"({type(exc).__name__}: {str(exc)[:80]})") from None
