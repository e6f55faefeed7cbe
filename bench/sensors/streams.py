"""Sensor models that turn ground-truth joints into the streams a robot or headset would receive.

Each model is a typed config (metres, seconds) and a pure function of (ground truth, seed): the same seed and
episode id give the same stream bit for bit.

- :class:`VRUpperBody` — inside-out body tracking on a VR headset: upper body only, accurate, real-time.
- :class:`SmartphoneFullBody` — a monocular phone tracker: full body, noisier (white plus slowly drifting
  error), delayed by the inference pipeline.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from bench.core.errors import ConfigError
from bench.geometry.skeletons import upper_body_joints
from bench.core.types import Episode, Stream

__all__ = ["VRUpperBody", "SmartphoneFullBody", "episode_rng"]


def episode_rng(seed: int, episode_id: str, salt: str) -> np.random.Generator:
    """A generator keyed by (seed, episode, purpose), stable across processes (no Python ``hash``)."""
    digest = hashlib.sha256(f"{seed}\0{episode_id}\0{salt}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def _ar1(rng: np.random.Generator, shape: tuple[int, ...], std: float, tau_frames: float) -> np.ndarray:
    """Stationary AR(1) noise along axis 0 with marginal std ``std`` and correlation time ``tau_frames``."""
    if std == 0:
        return np.zeros(shape)
    phi = float(np.exp(-1.0 / max(tau_frames, 1e-9)))
    eps = rng.normal(0.0, std * np.sqrt(1 - phi**2), size=shape)
    out = np.empty(shape)
    out[0] = rng.normal(0.0, std, size=shape[1:])
    for t in range(1, shape[0]):
        out[t] = phi * out[t - 1] + eps[t]
    return out


@dataclass(frozen=True, slots=True)
class VRUpperBody:
    """Headset upper-body tracker."""

    noise_std: float = 0.005                           # metres per axis, white
    joints: tuple[int, ...] | None = None              # indices it tracks; None: the layout's upper body
    delay: float = 0.0                                 # seconds

    def stream(self, ep: Episode, seed: int) -> Stream:
        gt = _gt(ep)
        joints = tuple(self.joints) if self.joints is not None else upper_body_joints(ep.skeleton)
        rng = episode_rng(seed, ep.id, "vr-upper")
        obs = gt[:, list(joints)] + rng.normal(0.0, self.noise_std, size=(gt.shape[0], len(joints), 3))
        return Stream("upper", obs, np.arange(gt.shape[0]) / ep.fps, joints, self.delay, self.noise_std)


@dataclass(frozen=True, slots=True)
class SmartphoneFullBody:
    """Phone full-body tracker: white noise plus a drifting error, delivered ``delay`` seconds late."""

    delay: float = 0.1              # seconds from capture to availability
    noise_std: float = 0.03         # metres per axis, white, per frame
    drift_std: float = 0.02         # metres per axis, AR(1) error that drifts slowly
    drift_tau: float = 0.5          # seconds, correlation time of the drift

    def __post_init__(self) -> None:
        if self.delay < 0 or self.noise_std < 0 or self.drift_std < 0 or self.drift_tau <= 0:
            raise ConfigError(f"SmartphoneFullBody needs delay, noise_std, drift_std >= 0 and drift_tau > 0, got {self}")

    def stream(self, ep: Episode, seed: int) -> Stream:
        gt = _gt(ep)
        rng = episode_rng(seed, ep.id, "phone-full")
        shape = gt.shape
        err = rng.normal(0.0, self.noise_std, size=shape) + _ar1(rng, shape, self.drift_std, self.drift_tau * ep.fps)
        std = float(np.hypot(self.noise_std, self.drift_std))
        return Stream("full", gt + err, np.arange(shape[0]) / ep.fps, tuple(range(shape[1])), self.delay, std)


def _gt(ep: Episode) -> np.ndarray:
    if ep.joints3d is None:
        raise ConfigError(f"episode {ep.id!r} has no ground-truth 3D joints to simulate sensors from")
    return ep.joints3d
