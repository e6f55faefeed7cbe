"""PCK and PCKh (MPII) for 2D keypoints, after MMPose and the original HRNet code (reference metrics.md b.2).

Reference implementations:

* MMPose ``mmpose/evaluation/metrics/keypoint_2d_metrics.py::MpiiPCKAccuracy`` and
  ``functional/keypoint_eval.py::{_calc_distances, _distance_acc, keypoint_pck_accuracy}``: a joint is correct when
  ``‖p̂ − p‖ / h < thr`` (strict), counted only where the ground truth is visible; the normalised distances are
  held in a float32 buffer.
* HRNet ``lib/dataset/mpii.py::evaluate``: the same with ``<=`` and float64 throughout.

Shapes: ``N`` persons, ``J`` joints, 2 image coordinates in pixels. ``visible (N, J)`` is the ground-truth
visibility (MPII ``joints_vis``; MMPose's ``mask``). All per-joint values are in percent.

Misses: a non-finite prediction (NaN/inf, e.g. a joint the method did not output) is an *incorrect* joint,
exactly as in both references (``NaN < thr`` is False). A non-finite ground truth is allowed only where the
joint is not visible; anywhere else it raises :class:`MetricError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from bench.core.errors import MetricError
from bench.core.arrays import as_float_array
from bench.metrics.base import Metric

__all__ = [
    "MPII_GROUPS",
    "MPII_MEAN_EXCLUDED",
    "MPII_HEAD_SC_BIAS",
    "SEGMENT_TO_HEAD_SIZE",
    "PCKhResult",
    "PCKResult",
    "head_size_from_boxes",
    "head_size_from_segment",
    "bbox_size",
    "torso_size",
    "normalised_distances",
    "pckh",
    "pckh_mean",
    "pck",
    "pck_mean",
    "PCKH",
    "PCK",
]

Convention = Literal["mmpose", "hrnet"]

# MPII joint order (bench.geometry.skeletons.MPII16): 0 r_ankle, 1 r_knee, 2 r_hip, 3 l_hip, 4 l_knee, 5 l_ankle, 6 pelvis,
# 7 thorax, 8 upper_neck, 9 head_top, 10 r_wrist, 11 r_elbow, 12 r_shoulder, 13 l_shoulder, 14 l_elbow, 15 l_wrist.
MPII_NUM_JOINTS = 16
MPII_UPPER_NECK = 8
MPII_HEAD_TOP = 9
# Groups as both references report them: a group is the plain mean of its (left, right) per-joint PCKh values.
MPII_GROUPS: dict[str, tuple[int, ...]] = {
    "Head": (9,),
    "Shoulder": (13, 12),
    "Elbow": (14, 11),
    "Wrist": (15, 10),
    "Hip": (3, 2),
    "Knee": (4, 1),
    "Ankle": (5, 0),
}
# Pelvis and thorax are masked out of the mean; the upper neck (8) stays in it although no group reports it.
MPII_MEAN_EXCLUDED: tuple[int, ...] = (6, 7)
# evaluatePCKh.m / MMPose / HRNet: head size = 0.6 x head-box diagonal, a box-based stand-in for the length of the
# head segment that PCKh was defined on (Andriluka et al. 2014).
MPII_HEAD_SC_BIAS = 0.6
# The official head size over the head_top - upper_neck segment, measured on the MPII validation ground truth
# (datasets/samples/mpii/mpii_gt_val.mat, the 2932 of 2958 persons with both joints annotated): median 0.7500,
# 5th-95th percentile 0.749999-0.750002 (the MPII head boxes were drawn from that segment). tests/metrics/test_pck.py
# measures it again.
SEGMENT_TO_HEAD_SIZE = 0.75


@dataclass(frozen=True, slots=True)
class PCKhResult:
    """PCKh of one evaluation.

    ``per_joint (J,)`` percent, NaN for a joint with no visible ground truth (MMPose writes -100 there, HRNet NaN;
    neither enters the mean because its count is 0). ``counts (J,)`` visible ground-truth joints.
    ``groups`` MPII group name → percent (only filled for the 16-joint MPII layout). ``mean`` the joint-count
    weighted mean over the joints not in ``excluded`` (percent), i.e. ``Σ correct / Σ visible`` over those joints.
    """

    per_joint: np.ndarray
    counts: np.ndarray
    groups: dict[str, float]
    mean: float
    threshold: float
    convention: Convention


@dataclass(frozen=True, slots=True)
class PCKResult:
    """Generic PCK: ``per_joint (J,)`` fraction correct per joint (NaN: no visible joint), ``mean`` their
    uniform mean over joints with at least one visible instance, as MMPose ``keypoint_pck_accuracy`` returns it
    (fractions in [0, 1], not percent, like MMPose's ``PCK@thr-…`` value)."""

    per_joint: np.ndarray
    counts: np.ndarray
    mean: float
    threshold: float


# --------------------------------------------------------------------------------------------------- normalisers


def head_size_from_boxes(boxes: np.ndarray) -> np.ndarray:
    """MPII head size ``0.6 × ‖br − tl‖₂`` in pixels, ``(N,)`` from head boxes ``(N, 4)`` as ``x1, y1, x2, y2``.

    >>> head_size_from_boxes(np.array([[0.0, 0.0, 30.0, 40.0]]))
    array([30.])
    """
    b = as_float_array(boxes, "boxes")
    if b.ndim != 2 or b.shape[1] != 4:
        raise MetricError(f"expected head boxes of shape (N, 4) as x1, y1, x2, y2, got {b.shape}")
    if not np.isfinite(b).all():
        raise MetricError(f"head boxes contain {int((~np.isfinite(b)).sum())} non-finite values")
    return MPII_HEAD_SC_BIAS * np.linalg.norm(b[:, 2:] - b[:, :2], axis=1)


def head_size_from_segment(joints: np.ndarray, visible: np.ndarray | None = None, *, head_top: int = MPII_HEAD_TOP,
                           upper_neck: int = MPII_UPPER_NECK, factor: float = SEGMENT_TO_HEAD_SIZE) -> np.ndarray:
    """Head-size substitute for datasets without head boxes: ``factor × ‖head_top − upper_neck‖₂``.

    ``joints (N, J, 2)`` ground-truth pixels, ``visible (N, J)`` optional; returns ``(N,)`` pixels, NaN where either
    joint is not visible or not finite (such a person cannot be scored; drop it before :func:`pckh`).

    The factor is calibrated against the official head size (0.6 × the head-box diagonal) on the MPII validation
    ground truth (:data:`SEGMENT_TO_HEAD_SIZE`). With the uncalibrated segment (``factor=1``) every threshold
    was 1/0.75 = 1.33 times too generous and PCKh read higher than the official protocol.
    For COCO-like layouts without a head top, pass other indices (e.g. a nose–neck proxy) and say so.

    >>> j = np.zeros((1, 16, 2)); j[0, 9] = [0.0, 0.0]; j[0, 8] = [3.0, 4.0]
    >>> head_size_from_segment(j)
    array([3.75])
    """
    j = as_float_array(joints, "joints")
    if j.ndim != 3 or j.shape[-1] != 2:
        raise MetricError(f"expected ground-truth joints of shape (N, J, 2), got {j.shape}")
    if not (0 <= head_top < j.shape[1] and 0 <= upper_neck < j.shape[1]):
        raise MetricError(f"head_top={head_top} and upper_neck={upper_neck} must index the {j.shape[1]} joints")
    if not (np.isfinite(factor) and factor > 0):
        raise MetricError(f"head-size factor must be a positive number, got {factor}")
    size = factor * np.linalg.norm(j[:, head_top] - j[:, upper_neck], axis=-1)
    if visible is not None:
        v = _visible_mask(visible, j.shape[:2])
        size = np.where(v[:, head_top] & v[:, upper_neck], size, np.nan)
    return np.where(np.isfinite(size), size, np.nan)


def bbox_size(boxes: np.ndarray) -> np.ndarray:
    """PCK bbox normaliser ``max(w, h)`` in pixels, ``(N,)`` from person boxes ``(N, 4)`` as ``x, y, w, h``.

    This is MMPose 0.x's ``np.max(bbox[2:])`` on ``xywh`` boxes. MMPose 1.x's ``PCKAccuracy`` keeps that slice
    although its datasets store ``xyxy`` boxes (it would take ``max(x2, y2)``); that is not replicated here.

    >>> bbox_size(np.array([[10.0, 20.0, 30.0, 60.0]]))
    array([60.])
    """
    b = as_float_array(boxes, "boxes")
    if b.ndim != 2 or b.shape[1] != 4:
        raise MetricError(f"expected person boxes of shape (N, 4) as x, y, w, h, got {b.shape}")
    return np.max(b[:, 2:], axis=1)


def torso_size(joints: np.ndarray, a: int, b: int) -> np.ndarray:
    """tPCK normaliser ``‖joints[:, a] − joints[:, b]‖₂`` in pixels, ``(N,)`` from ground truth ``(N, J, 2)``.

    MMPose's JHMDB setting uses joints 4 and 5 of its layout (a shoulder and the opposite hip); for COCO-17 the
    analogue is left_shoulder (5) – right_hip (12). MMPose falls back to the *predicted* torso when the ground
    truth one is under 1 px; that fallback is not replicated (such a person raises in :func:`pck`).
    """
    j = as_float_array(joints, "joints")
    if j.ndim != 3 or j.shape[-1] != 2:
        raise MetricError(f"expected ground-truth joints of shape (N, J, 2), got {j.shape}")
    if not (0 <= a < j.shape[1] and 0 <= b < j.shape[1]):
        raise MetricError(f"torso joints {a} and {b} must index the {j.shape[1]} joints")
    return np.linalg.norm(j[:, a] - j[:, b], axis=-1)


# --------------------------------------------------------------------------------------------------- core


def _visible_mask(visible: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    v = np.asarray(visible)
    if v.shape != shape:
        raise MetricError(f"expected a visibility mask of shape {shape} (N, J), got {v.shape}")
    if v.dtype != bool:
        vf = as_float_array(v, "visible")
        if not np.isfinite(vf).all():
            raise MetricError("visibility mask contains non-finite values; expected 0/1 or booleans")
        v = vf > 0  # MPII joints_vis is 0/1; COCO-style 2 ("visible") also counts
    return v


def normalised_distances(pred: np.ndarray, target: np.ndarray, visible: np.ndarray, norm: np.ndarray, *,
                         pred_offset: float = 0.0, convention: Convention = "mmpose") -> tuple[np.ndarray, np.ndarray]:
    """``(d (N, J), mask (N, J))``: ``‖pred + pred_offset − target‖₂ / norm[n]`` and the visible-joint mask.

    ``pred``, ``target`` ``(N, J, 2)`` pixels; ``norm (N,)`` pixels, finite and > 0. ``d`` is NaN where ``mask`` is
    False (not visible) and also where the prediction is not finite (a miss: never correct). With
    ``convention="mmpose"`` ``d`` is rounded to float32 as MMPose's distance buffer is; ``"hrnet"`` keeps float64.
    ``pred_offset``: both references add +1.0 to 0-based predictions because MPII's values are MATLAB 1-based;
    pass 1.0 when the predictions are 0-based and the targets are the raw MPII values.
    """
    if convention not in ("mmpose", "hrnet"):
        raise MetricError(f"unknown PCK convention {convention!r}; expected 'mmpose' (<) or 'hrnet' (<=)")
    p = as_float_array(pred, "pred")
    t = as_float_array(target, "target")
    if t.ndim != 3 or t.shape[-1] != 2:
        raise MetricError(f"expected targets of shape (N, J, 2) pixels, got {t.shape}")
    if p.shape != t.shape:
        raise MetricError(f"expected predictions and targets of the same shape (N, J, 2), got {p.shape} and {t.shape}")
    mask = _visible_mask(visible, t.shape[:2])
    bad_t = mask & ~np.isfinite(t).all(axis=-1)
    if bad_t.any():
        n, j = np.argwhere(bad_t)[0]
        raise MetricError(f"targets are non-finite at {int(bad_t.sum())} visible joints, first at person {n}, "
                          f"joint {j}; mark them not visible")
    h = as_float_array(norm, "norm")
    if h.shape != (t.shape[0],):
        raise MetricError(f"expected one normaliser per person, shape ({t.shape[0]},), got {h.shape}")
    bad_h = ~(np.isfinite(h) & (h > 0))
    if bad_h.any():
        # MMPose silently drops persons with a 0 normaliser and maps negative ones to 1e6; an unscoreable person is
        # a data problem the table should not hide, so it is reported instead.
        n = int(np.argmax(bad_h))
        raise MetricError(f"normalisers must be finite and > 0 pixels, found {int(bad_h.sum())} bad ones, first "
                          f"{h[n]!r} at person {n}; drop those persons first")
    with np.errstate(invalid="ignore", over="ignore"):
        d = np.linalg.norm(p + pred_offset - t, axis=-1) / h[:, None]
    d = np.where(mask, d, np.nan)
    if convention == "mmpose":
        d = d.astype(np.float32).astype(np.float64)
    return d, mask


def _correct(d: np.ndarray, thr: float, convention: Convention) -> np.ndarray:
    # NaN compares False under both operators, so a missing prediction is an incorrect joint.
    with np.errstate(invalid="ignore"):
        if convention == "mmpose":
            return d < np.float32(thr)  # MMPose compares its float32 buffer
        return d <= thr


def _check_thr(thr: float) -> float:
    if not (np.isfinite(thr) and thr >= 0):
        raise MetricError(f"PCK threshold must be a finite number >= 0, got {thr!r}")
    return float(thr)


def pckh(pred: np.ndarray, target: np.ndarray, visible: np.ndarray, head_size: np.ndarray, *, thr: float = 0.5,
         convention: Convention = "mmpose", pred_offset: float = 0.0,
         excluded: tuple[int, ...] = MPII_MEAN_EXCLUDED) -> PCKhResult:
    """PCKh@``thr`` of ``pred (N, J, 2)`` against ``target (N, J, 2)`` pixels, ``head_size (N,)`` pixels.

    ``convention="mmpose"`` (default): correct iff ``d < thr``; ``"hrnet"``: ``d <= thr``. ``J`` is 16 for MPII
    (groups and the pelvis/thorax mask need that layout); other layouts get per-joint values and a count-weighted
    mean over all joints not in ``excluded`` (pass ``excluded=()``). PCKh@0.1 is ``thr=0.1`` (MMPose after PR
    #773); HRNet's "Mean@0.1" is in fact ``thr=0.11`` (``pckAll[11]``).

    >>> t = np.zeros((1, 16, 2)); p = t.copy(); p[0, 0] = [5.0, 0.0]    # joint 0 off by exactly 0.5 head sizes
    >>> r = pckh(p, t, np.ones((1, 16)), np.array([10.0]))
    >>> float(r.per_joint[0]), r.groups["Ankle"], round(r.mean, 4)       # 13 of the 14 scored joints correct
    (0.0, 50.0, 92.8571)
    >>> float(pckh(p, t, np.ones((1, 16)), np.array([10.0]), convention="hrnet").per_joint[0])
    100.0
    """
    thr = _check_thr(thr)
    d, mask = normalised_distances(pred, target, visible, head_size, pred_offset=pred_offset, convention=convention)
    j = d.shape[1]
    if any(not 0 <= k < j for k in excluded):
        raise MetricError(f"excluded joints {excluded} must index the {j} joints")
    correct = _correct(d, thr, convention) & mask
    counts = mask.sum(axis=0)
    hits = correct.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_joint = np.where(counts > 0, 100.0 * hits / np.maximum(counts, 1), np.nan)
    keep = np.ones(j, dtype=bool)
    keep[list(excluded)] = False
    total = counts[keep].sum()
    # Σ PCKh_j · count_j / Σ count_j, which is Σ hits / Σ counts over the kept joints.
    mean = float(100.0 * hits[keep].sum() / total) if total > 0 else float("nan")
    groups: dict[str, float] = {}
    if j == MPII_NUM_JOINTS:
        groups = {name: float(np.mean(per_joint[list(idx)])) for name, idx in MPII_GROUPS.items()}
    return PCKhResult(per_joint=per_joint, counts=counts, groups=groups, mean=mean, threshold=thr,
                      convention=convention)


def pckh_mean(pred: np.ndarray, target: np.ndarray, visible: np.ndarray, head_size: np.ndarray, *,
              thr: float = 0.5, convention: Convention = "mmpose", pred_offset: float = 0.0) -> float:
    """The MPII mean PCKh (percent) of :func:`pckh` for 16-joint MPII inputs; a mean of other layouts raises."""
    t = as_float_array(target, "target")
    if t.ndim != 3 or t.shape[1] != MPII_NUM_JOINTS:
        raise MetricError(f"expected MPII targets of shape (N, 16, 2), got {t.shape}; use pckh(..., excluded=...) "
                          f"for other layouts")
    return pckh(pred, t, visible, head_size, thr=thr, convention=convention, pred_offset=pred_offset).mean


def pck(pred: np.ndarray, target: np.ndarray, visible: np.ndarray, norm: np.ndarray, *, thr: float = 0.05,
        convention: Convention = "mmpose") -> PCKResult:
    """Generic PCK@``thr`` with any per-person normaliser ``norm (N,)`` pixels (``bbox_size``, ``torso_size``).

    As MMPose ``keypoint_pck_accuracy``: per-joint fraction of visible instances with ``d < thr``, and the
    *uniform* mean over joints that have any visible instance (not count-weighted, unlike MPII's PCKh mean).

    >>> t = np.zeros((2, 2, 2)); p = t.copy(); p[1, 1] = [3.0, 0.0]     # 3 px off with a 50 px box: 0.06 > 0.05
    >>> r = pck(p, t, np.ones((2, 2)), np.array([50.0, 50.0]))
    >>> r.per_joint.tolist(), r.mean
    ([1.0, 0.5], 0.75)
    """
    thr = _check_thr(thr)
    d, mask = normalised_distances(pred, target, visible, norm, convention=convention)
    correct = _correct(d, thr, convention) & mask
    counts = mask.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_joint = np.where(counts > 0, correct.sum(axis=0) / np.maximum(counts, 1), np.nan)
    valid = counts > 0
    mean = float(per_joint[valid].mean()) if valid.any() else 0.0  # MMPose returns 0 when nothing is valid
    return PCKResult(per_joint=per_joint, counts=counts, mean=mean, threshold=thr)


def pck_mean(pred: np.ndarray, target: np.ndarray, visible: np.ndarray, norm: np.ndarray, *, thr: float = 0.05,
             convention: Convention = "mmpose") -> float:
    """The mean of :func:`pck` (fraction in [0, 1])."""
    return pck(pred, target, visible, norm, thr=thr, convention=convention).mean


PCKH = Metric("pckh", "higher", "%",
              "MPII PCKh@0.5: joint-count-weighted mean over visible joints, pelvis/thorax masked, d < 0.5 head sizes",
              pckh_mean, reference="MMPose keypoint_2d_metrics.py::MpiiPCKAccuracy")
PCK = Metric("pck", "higher", "fraction",
             "PCK@thr with a per-person normaliser (bbox max side or torso), uniform mean over joints",
             pck_mean, reference="MMPose functional/keypoint_eval.py::keypoint_pck_accuracy")
