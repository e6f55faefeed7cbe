"""Joint angles from 3D joints: the hip and knee angles of paper 002 and their per-frame confidence.

Each angle is the angle at a middle joint ``b`` between the segments ``u = a − b`` and ``v = c − b``,
``θ = atan2(‖u × v‖, u · v)`` in degrees, in [0°, 180°]. Hip = shoulder–hip–knee, knee = hip–knee–ankle, on
each side. An angle's confidence in a frame is the minimum of its three joints' confidences.

Shapes: ``T`` frames, ``J`` joints, ``A`` angles. Positions in any length unit, angles in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bench.core.arrays import as_float_array
from bench.core.errors import MetricError
from bench.core.types import Skeleton

__all__ = ["AngleSpec", "hip_knee_specs", "joint_angles", "angle_confidence", "wrap_degrees"]


@dataclass(frozen=True, slots=True)
class AngleSpec:
    """The angle at joint ``b`` between segments ``b→a`` and ``b→c`` (indices into the skeleton's joints)."""

    name: str
    a: int
    b: int
    c: int


# Per layout: (shoulder, hip, knee, ankle) joint names on the left, then on the right. Where a layout has no ankle
# its nearest point stands in (Kinect "foot", Unity "Foot" bone = ankle joint), as in bench.geometry.skeletons.
_HIP_KNEE_NAMES: dict[str, tuple[tuple[str, str, str, str], tuple[str, str, str, str]]] = {
    "coco17": (("left_shoulder", "left_hip", "left_knee", "left_ankle"),
               ("right_shoulder", "right_hip", "right_knee", "right_ankle")),
    "mpii16": (("l_shoulder", "l_hip", "l_knee", "l_ankle"), ("r_shoulder", "r_hip", "r_knee", "r_ankle")),
    "cad60": (("LEFT_SHOULDER", "LEFT_HIP", "LEFT_KNEE", "LEFT_FOOT"),
              ("RIGHT_SHOULDER", "RIGHT_HIP", "RIGHT_KNEE", "RIGHT_FOOT")),
    "kard15": (("LeftShoulder", "LeftHip", "LeftKnee", "LeftFoot"),
               ("RightShoulder", "RightHip", "RightKnee", "RightFoot")),
    "unity18": (("LeftUpperArm", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot"),
                ("RightUpperArm", "RightUpperLeg", "RightLowerLeg", "RightFoot")),
    "blazepose33": (("left_shoulder", "left_hip", "left_knee", "left_ankle"),
                    ("right_shoulder", "right_hip", "right_knee", "right_ankle")),
}


def hip_knee_specs(skeleton: Skeleton) -> tuple[AngleSpec, ...]:
    """The four angles of paper 002 in its column order: left hip, right hip, left knee, right knee.

    >>> from bench.geometry.skeletons import COCO17
    >>> [(s.name, s.a, s.b, s.c) for s in hip_knee_specs(COCO17)][:1]
    [('left_hip', 5, 11, 13)]
    """
    if skeleton.name not in _HIP_KNEE_NAMES:
        raise MetricError(f"no hip/knee joint names known for skeleton {skeleton.name!r}; expected one of "
                          f"{', '.join(_HIP_KNEE_NAMES)} or build AngleSpec tuples yourself")
    (ls, lh, lk, la), (rs, rh, rk, ra) = _HIP_KNEE_NAMES[skeleton.name]
    i = skeleton.index
    return (AngleSpec("left_hip", i(ls), i(lh), i(lk)), AngleSpec("right_hip", i(rs), i(rh), i(rk)),
            AngleSpec("left_knee", i(lh), i(lk), i(la)), AngleSpec("right_knee", i(rh), i(rk), i(ra)))


def _spec_index(specs: Sequence[AngleSpec], num_joints: int) -> np.ndarray:
    if len(specs) == 0:
        raise MetricError("expected at least one AngleSpec, got none")
    idx = np.array([(s.a, s.b, s.c) for s in specs], dtype=np.int64)  # (A, 3)
    if (idx < 0).any() or (idx >= num_joints).any():
        bad = next(s for s in specs if not all(0 <= k < num_joints for k in (s.a, s.b, s.c)))
        raise MetricError(f"angle {bad.name!r} uses joints ({bad.a}, {bad.b}, {bad.c}), outside 0..{num_joints - 1}")
    return idx


def joint_angles(joints: np.ndarray, specs: Sequence[AngleSpec]) -> np.ndarray:
    """Angles ``(T, A)`` degrees in [0, 180] from joints ``(T, J, 3)``.

    NaN where any of the three joints is not finite (a dropped part) or a segment has zero length (the angle is
    undefined; ``atan2(0, 0) = 0`` would silently report a straight joint).

    >>> j = np.array([[[0.0, 1, 0], [0, 0, 0], [1, 0, 0]]])
    >>> joint_angles(j, [AngleSpec("x", 0, 1, 2)])
    array([[90.]])
    """
    x = as_float_array(joints, "joints")
    if x.ndim != 3 or x.shape[-1] != 3:
        raise MetricError(f"expected joints of shape (T, J, 3), got {x.shape}")
    idx = _spec_index(specs, x.shape[1])
    a, b, c = x[:, idx[:, 0]], x[:, idx[:, 1]], x[:, idx[:, 2]]  # (T, A, 3) each
    u, v = a - b, c - b
    with np.errstate(invalid="ignore"):
        theta = np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), (u * v).sum(axis=-1)))
        degenerate = (np.linalg.norm(u, axis=-1) == 0) | (np.linalg.norm(v, axis=-1) == 0)
    return np.where(degenerate, np.nan, theta)


def angle_confidence(confidence: np.ndarray, specs: Sequence[AngleSpec]) -> np.ndarray:
    """``(T, A)``: the smallest confidence of each angle's three joints, from ``confidence (T, J)``.

    An angle is detected at ``ε`` exactly when this value is ``>= ε``, which is what makes the curves over many
    thresholds one comparison. NaN confidences count as absent (they compare False).
    """
    c = as_float_array(confidence, "confidence")
    if c.ndim != 2:
        raise MetricError(f"expected confidences of shape (T, J), got {c.shape}")
    idx = _spec_index(specs, c.shape[1])
    return c[:, idx].min(axis=-1)  # NaN propagates through min, and NaN >= ε is False


def wrap_degrees(d: np.ndarray) -> np.ndarray:
    """``d`` wrapped into (−180, 180] degrees.

    >>> wrap_degrees(np.array([180.0, -180.0, 190.0, 540.0, -190.0]))
    array([ 180.,  180., -170.,  180.,  170.])
    """
    d = np.asarray(d, dtype=np.float64)
    return d - 360.0 * np.ceil((d - 180.0) / 360.0)
