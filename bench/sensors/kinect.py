"""A Kinect-v1-like skeleton tracker: depth-dependent jitter, dropouts, NITE confidences, left/right swaps.

What it imitates (OpenNI/NITE on a Kinect v1):

- Jitter grows with distance: the depth error of the sensor grows about quadratically with range
  (Khoshelham & Elberink, Sensors 2012: ~1.5 mm at 1 m to ~4 cm at 5 m); skeleton joints add fitting error on
  top, larger at the extremities. Here ``std(z) = base_std + depth_coeff * z**2`` metres per axis, times a
  per-joint factor, correlated over a few frames (the tracker smooths).
- NITE reports a position confidence per joint in {0, 0.5, 1}: 1 tracked, 0.5 inferred (occluded; the
  position is a guess, with a larger, slowly varying error), 0 lost (here the position becomes NaN).
- Lost and inferred joints come in runs of several frames (Markov on/off), not as isolated frames.
- Occasionally the tracker swaps the left and right limbs for a few frames (a known glitch when the subject is
  sideways or the legs cross).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from bench.sensors.streams import episode_rng
from bench.core.errors import ConfigError
from bench.core.types import Skeleton

__all__ = ["KinectModel"]

_EXTREMITY = ("hand", "wrist", "foot", "ankle", "toe", "heel")
_CORE = ("torso", "neck", "head", "pelvis", "hips", "spine", "chest", "thorax")


def _runs(rng: np.random.Generator, shape: tuple[int, int], p_start: float, mean_len: float) -> np.ndarray:
    """(T, J) bool: Markov on/off runs that start with probability ``p_start`` and last ``mean_len`` frames."""
    T, J = shape
    p_stop = 1.0 / max(mean_len, 1.0)
    start = rng.random(shape) < p_start
    stop = rng.random(shape) < p_stop
    on = np.zeros(shape, dtype=bool)
    cur = np.zeros(J, dtype=bool)
    for t in range(T):
        cur = np.where(cur, ~stop[t], start[t])
        on[t] = cur
    return on


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, ...], tau: float) -> np.ndarray:
    """Unit-variance AR(1) noise along axis 0 with correlation time ``tau`` frames."""
    phi = float(np.exp(-1.0 / max(tau, 1e-6)))
    eps = rng.normal(0.0, np.sqrt(1 - phi**2), size=shape)
    out = np.empty(shape)
    out[0] = rng.normal(0.0, 1.0, size=shape[1:])
    for t in range(1, shape[0]):
        out[t] = phi * out[t - 1] + eps[t]
    return out


@dataclass(frozen=True, slots=True)
class KinectModel:
    """Sensor model parameters (metres, frames)."""

    base_std: float = 0.006          # metres per axis at zero range
    depth_coeff: float = 0.0015      # metres per axis per m² of range
    depth_axis_factor: float = 1.6   # the range axis is noisier than the image axes
    tau: float = 2.0                 # frames, correlation time of the jitter
    extremity_factor: float = 1.8    # hands and feet jitter more ...
    core_factor: float = 0.7         # ... than head and torso
    p_drop: float = 0.004            # per joint-frame probability that a lost run starts
    drop_len: float = 6.0            # mean length of a lost run, frames
    p_infer: float = 0.012           # per joint-frame probability that an inferred run starts
    infer_len: float = 10.0          # mean length of an inferred run, frames
    infer_std: float = 0.04          # metres, extra error of an inferred joint
    p_swap: float = 0.003            # per frame probability that a left/right swap starts
    swap_len: float = 6.0            # mean length of a swap, frames
    max_range: float = 4.5           # metres; beyond it every joint is lost

    def __post_init__(self) -> None:
        for name in ("base_std", "depth_coeff", "p_drop", "p_infer", "p_swap", "infer_std"):
            if getattr(self, name) < 0:
                raise ConfigError(f"KinectModel.{name} must be >= 0, got {getattr(self, name)}")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def observe(self, joints: np.ndarray, skeleton: Skeleton, *, sensor: np.ndarray, seed: int,
                episode_id: str, forward: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Noisy joints and NITE-style confidences.

        joints:   (T, J, 3) metres, ground truth in ``skeleton``'s layout, world frame
        sensor:   (3,) metres, sensor position in the same frame
        forward:  (3,) the sensor's viewing direction (default: towards the mean of the joints)
        returns:  noisy (T, J, 3) metres with NaN where lost, confidence (T, J) in {0, 0.5, 1}
        """
        x = np.asarray(joints, dtype=float)
        if x.ndim != 3 or x.shape[1:] != (skeleton.num_joints, 3):
            raise ConfigError(f"expected joints of shape (T, {skeleton.num_joints}, 3), got {x.shape}")
        rng = episode_rng(seed, episode_id, "kinect")
        T, J, _ = x.shape
        sensor = np.asarray(sensor, dtype=float)
        if forward is None:
            forward = np.nanmean(x.reshape(-1, 3), axis=0) - sensor
        fwd = np.asarray(forward, dtype=float) / np.linalg.norm(forward)
        rel = x - sensor
        depth = np.clip(rel @ fwd, 0.0, None)                                      # (T, J) metres
        names = [n.lower() for n in skeleton.joints]
        factor = np.array([self.extremity_factor if any(k in n for k in _EXTREMITY) else
                           self.core_factor if any(k in n for k in _CORE) else 1.0 for n in names])
        std = (self.base_std + self.depth_coeff * depth**2) * factor                # (T, J)
        # Jitter in a sensor-aligned basis so that the range axis can be noisier.
        up = np.array([0.0, 1.0, 0.0])
        side = np.cross(up, fwd)
        side = side / max(np.linalg.norm(side), 1e-9)
        basis = np.stack([side, np.cross(fwd, side), fwd])                         # (3, 3) rows
        n = _smooth_noise(rng, (T, J, 3), self.tau) * np.array([1.0, 1.0, self.depth_axis_factor])
        out = x + (n * std[..., None]) @ basis
        # Swaps first (they act on the tracker's output), then inferred and lost joints.
        swap = _runs(rng, (T, 1), self.p_swap, self.swap_len)[:, 0]
        if swap.any() and skeleton.flip_pairs:
            perm = np.arange(J)
            for a, b in skeleton.flip_pairs:
                perm[a], perm[b] = b, a
            out[swap] = out[swap][:, perm]
        conf = np.ones((T, J))
        inferred = _runs(rng, (T, J), self.p_infer * factor / factor.mean(), self.infer_len)
        out = np.where(inferred[..., None], out + self.infer_std * _smooth_noise(rng, (T, J, 3), 15.0), out)
        conf[inferred] = 0.5
        lost = _runs(rng, (T, J), self.p_drop * factor / factor.mean(), self.drop_len) | (depth > self.max_range)
        lost |= ~np.isfinite(x).all(axis=-1)      # layout joints the body does not have
        out[lost] = np.nan
        conf[lost] = 0.0
        return out, conf
