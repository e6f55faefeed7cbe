"""What the joint-angle methods share: raw angles from joints (paper 002 section 3.5), the prediction they
return, and the training fingerprint of the learned ones' checkpoint cache (the cache is :mod:`bench.core.cache`)."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import numpy as np

from bench.core.errors import MethodError, MetricError
from bench.geometry.angles import angle_confidence, hip_knee_specs, joint_angles
from bench.core.types import Episode, Prediction

__all__ = ["ANGLE_NAMES", "angle_prediction", "raw_angles", "training_hash"]

# Column order of every angle array of the task (paper 002, Table 1 / Fig. 6 order of bench.metrics.angles).
ANGLE_NAMES = ("left_hip", "right_hip", "left_knee", "right_knee")


def raw_angles(ep: Episode) -> tuple[np.ndarray, np.ndarray]:
    """Section 3.5: ``(angles (T, A) degrees, confidence (T, A) in [0, 1])`` from ``ep.joints3d``.

    Each angle comes from its three joints by vector algebra (:func:`bench.geometry.angles.joint_angles`); its
    confidence is the smallest of the three joints' confidences (the part "maximum beliefs"), so that the
    threshold test of section 3.5 on each part is one test on the angle. NaN angles (a lost joint) get
    confidence 0; without per-joint confidences every finite angle gets 1.
    """
    if ep.joints3d is None:
        raise MethodError(f"episode {ep.id!r} has no joints3d; the joint-angle methods read the noisy 3D skeleton")
    try:
        specs = hip_knee_specs(ep.skeleton)
        ang = joint_angles(ep.joints3d, specs)                                  # (T, A) degrees
        conf = (np.ones_like(ang) if ep.confidence is None
                else np.nan_to_num(angle_confidence(ep.confidence, specs), nan=0.0))
    except MetricError as exc:
        raise MethodError(f"episode {ep.id!r}: {exc}") from None
    conf = np.where(np.isfinite(ang), np.clip(conf, 0.0, 1.0), 0.0)
    return ang, conf


def angle_prediction(ep: Episode, angles: np.ndarray, confidence: np.ndarray) -> Prediction:
    return Prediction(episode_id=ep.id, angles=np.asarray(angles, dtype=np.float64),
                      angle_confidence=np.asarray(confidence, dtype=np.float64))


def training_hash(episodes: Sequence[Episode]) -> str:
    """16 hex digits over the training episodes' ids and the arrays a joint-angle method learns from."""
    h = hashlib.sha256()
    for ep in episodes:
        h.update(ep.id.encode() + b"\0" + f"{ep.fps:.9g}".encode())
        for arr in (ep.angles, ep.joints3d, ep.confidence):
            if arr is None:
                h.update(b"none")
            else:
                a = np.ascontiguousarray(arr, dtype=np.float64)
                h.update(str(a.shape).encode())
                h.update(a.tobytes())
    return h.hexdigest()[:16]