"""Keypoint HOTA as PoseTrack21 scores multi-person pose tracking (Doering et al., CVPR 2022; its evaluation kit
``eval/posetrack21``: ``datasets/posetrack.py`` for the similarity, ``metrics/hota_pose.py`` for the metric).

Every joint is tracked as its own point set, and HOTA (Luiten et al. 2021; bench.metrics.hota) is computed per
joint, then averaged:

- **similarity** of a ground-truth joint and a predicted one: ``d`` = their distance over the person's head size
  (0.6 x the head-box diagonal, as PCKh), ``s = max(0, 1 - d / 0.5001)``: 1 at the same point, 0 from half a head
  size on (PoseTrack's PCKh@0.5 match). A joint missing on either side has similarity 0. (PoseTrack marks a
  missing joint by a zero coordinate; here it is NaN, which :func:`keypoint_similarity` treats the same way.)
- **matching**, per frame and joint: the Hungarian assignment on that similarity alone (PoseTrack21's kit does not
  weight it by the global alignment score that box HOTA uses); a pair counts at threshold ``alpha`` when
  ``s >= alpha``. TP, FN and FP count the joints present in the frame; association counts (TPA, FNA, FPA) use
  the number of frames in which each track has that joint.
- **per sequence**, the "total" column is the mean over joints of every score (HOTA, DetA, ...) and the sum of the
  counts; **sequences combine** as the kit combines them: counts summed, AssA / AssRe / AssPr and LocA weighted by
  TP, and DetA, DetRe, DetPr and HOTA recomputed from the summed counts, in every column including the total.

Two deliberate differences from the kit, mirror images of one quirk: a frame with predictions and no ground-truth
person adds that frame's predicted joints as false positives, and a frame with ground truth and no prediction adds
that frame's GT joints as misses; the kit adds the whole sequence's count in both cases, once per such frame
(``eval_sequence``: ``+= num_tracker_joints`` / ``+= num_gt_joints``). Everything else equals the kit to 1e-12
on seeded sequences (``tests/metrics/test_pose_hota_kit.py``, a transcription of the kit's code path).
Reported numbers are means over the 19 thresholds 0.05..0.95, in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from bench.core.errors import MetricError
from bench.metrics.hota import ALPHAS, combined_counts
from bench.metrics.tracking import PoseFrame

__all__ = ["PoseHotaResult", "keypoint_similarity", "pose_hota", "combine_pose_hota"]

_EPS = np.finfo(float).eps
_SLOPE = 1 / 0.5001            # similarity 0 from half a head size on, as PoseTrack21's distance2sim


def keypoint_similarity(gt: np.ndarray, pr: np.ndarray, head: np.ndarray) -> np.ndarray:
    """``(G, P, J)`` similarity ``max(0, 1 - d / 0.5001)``, ``d`` the distance over the ground truth's head size;
    0 where either joint is missing (NaN or a non-positive coordinate, PoseTrack's mark)."""
    gt, pr, head = (np.asarray(x, dtype=float) for x in (gt, pr, head))
    d = np.linalg.norm(gt[:, None] - pr[None], axis=-1) / head[:, None, None]
    ok = _present(gt)[:, None] & _present(pr)[None]
    return np.where(ok, np.maximum(0.0, 1.0 - _SLOPE * np.where(ok, d, 0.0)), 0.0)


def _present(kp: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.isfinite(kp).all(-1) & (kp > 0).all(-1)


@dataclass(frozen=True, slots=True, eq=False)
class PoseHotaResult:
    """``(19, J + 1)`` arrays: one column per joint, then the total column (module docstring)."""

    tp: np.ndarray
    fn: np.ndarray
    fp: np.ndarray
    ass_a: np.ndarray
    ass_re: np.ndarray
    ass_pr: np.ndarray
    loc_a: np.ndarray
    det_a: np.ndarray
    det_re: np.ndarray
    det_pr: np.ndarray
    hota: np.ndarray

    def summary(self, joint: int = -1) -> dict[str, float]:
        """Means over the thresholds of one column (default: the total)."""
        return {name: float(np.mean(getattr(self, field)[:, joint])) for name, field in (
            ("HOTA", "hota"), ("DetA", "det_a"), ("AssA", "ass_a"), ("LocA", "loc_a"), ("DetRe", "det_re"),
            ("DetPr", "det_pr"), ("AssRe", "ass_re"), ("AssPr", "ass_pr"))}


def _final(tp, fn, fp, ass_a, ass_re, ass_pr, loc_a, *, average: bool) -> PoseHotaResult:
    det_re = tp / np.maximum(1, tp + fn)
    det_pr = tp / np.maximum(1, tp + fp)
    det_a = tp / np.maximum(1, tp + fn + fp)
    hota = np.sqrt(det_a * ass_a)
    if average:       # a sequence: append the total column (sums of counts, means of scores over joints)
        def mean(x):
            return np.concatenate([x, x.mean(axis=1, keepdims=True)], axis=1)

        def total(x):
            return np.concatenate([x, x.sum(axis=1, keepdims=True)], axis=1)

        tp, fn, fp = total(tp), total(fn), total(fp)
        ass_a, ass_re, ass_pr, loc_a, det_a, det_re, det_pr, hota = map(
            mean, (ass_a, ass_re, ass_pr, loc_a, det_a, det_re, det_pr, hota))
    return PoseHotaResult(tp, fn, fp, ass_a, ass_re, ass_pr, loc_a, det_a, det_re, det_pr, hota)


def pose_hota(frames: Sequence[PoseFrame]) -> PoseHotaResult:
    """Keypoint HOTA of one sequence of :class:`bench.metrics.tracking.PoseFrame` (module docstring)."""
    if not frames:
        raise MetricError("pose HOTA needs at least one frame")
    joints = {f.gt_joints.shape[1] for f in frames if f.gt_joints.size} | {f.pred_joints.shape[1] for f in frames if f.pred_joints.size}
    if len(joints) > 1:
        raise MetricError(f"frames disagree on the number of joints: {sorted(joints)}")
    n_j = joints.pop() if joints else 0
    if n_j == 0:
        raise MetricError("pose HOTA needs frames with joints")
    n_a = len(ALPHAS)
    gt_index = {g: i for i, g in enumerate(sorted({int(x) for f in frames for x in f.gt_ids}))}
    pr_index = {p: i for i, p in enumerate(sorted({int(x) for f in frames for x in f.pred_ids}))}
    present_gt = [_present(f.gt_joints) if len(f.gt_ids) else np.zeros((0, n_j), bool) for f in frames]
    present_pr = [_present(f.pred_joints) if len(f.pred_ids) else np.zeros((0, n_j), bool) for f in frames]
    gt_joints = sum(p.sum(axis=0) for p in present_gt).astype(float)           # (J,)
    pr_joints = sum(p.sum(axis=0) for p in present_pr).astype(float)
    zeros = np.zeros((n_a, n_j))
    ones = np.ones((n_a, n_j))
    if not pr_index or pr_joints.sum() == 0:
        return _final(zeros.copy(), np.broadcast_to(gt_joints, (n_a, n_j)).copy(), zeros.copy(), zeros.copy(),
                      zeros.copy(), zeros.copy(), ones.copy(), average=True)
    if not gt_index or gt_joints.sum() == 0:
        return _final(zeros.copy(), zeros.copy(), np.broadcast_to(pr_joints, (n_a, n_j)).copy(), zeros.copy(),
                      zeros.copy(), zeros.copy(), ones.copy(), average=True)
    n_g, n_p = len(gt_index), len(pr_index)
    gt_len, pr_len = np.zeros((n_g, 1, n_j)), np.zeros((1, n_p, n_j))
    tp, fn, fp, loc = zeros.copy(), zeros.copy(), zeros.copy(), zeros.copy()
    matches = np.zeros((n_a, n_g, n_p, n_j))
    for f, pg, pp in zip(frames, present_gt, present_pr):
        g = np.array([gt_index[int(x)] for x in f.gt_ids], dtype=int)
        h = np.array([pr_index[int(x)] for x in f.pred_ids], dtype=int)
        if len(g):
            np.add.at(gt_len, (g, 0), pg)
        if len(h):
            np.add.at(pr_len, (0, h), pp)
        n_gt_t, n_pr_t = pg.sum(axis=0), pp.sum(axis=0)
        if len(g) == 0 or len(h) == 0:
            fn += n_gt_t
            fp += n_pr_t
            continue
        sim = keypoint_similarity(f.gt_joints, f.pred_joints, f.head_sizes)                       # (G, P, J)
        for j in range(n_j):
            rows, cols = linear_sum_assignment(-sim[:, :, j])
            s = sim[rows, cols, j]
            for a, alpha in enumerate(ALPHAS):
                keep = s >= alpha - _EPS
                k = int(keep.sum())
                tp[a, j] += k
                fn[a, j] += n_gt_t[j] - k
                fp[a, j] += n_pr_t[j] - k
                if k:
                    loc[a, j] += s[keep].sum()
                    np.add.at(matches[a, :, :, j], (g[rows[keep]], h[cols[keep]]), 1)
    ass_a, ass_re, ass_pr = zeros.copy(), zeros.copy(), zeros.copy()
    for a in range(n_a):
        m = matches[a]                                                      # (G, P, J)
        denom = np.maximum(1, tp[a])
        ass_a[a] = np.sum(m * (m / np.maximum(1, gt_len + pr_len - m)), axis=(0, 1)) / denom
        ass_re[a] = np.sum(m * (m / np.maximum(1, gt_len)), axis=(0, 1)) / denom
        ass_pr[a] = np.sum(m * (m / np.maximum(1, pr_len)), axis=(0, 1)) / denom
    loc_a = np.maximum(1e-10, loc) / np.maximum(1e-10, tp)
    return _final(tp, fn, fp, ass_a, ass_re, ass_pr, loc_a, average=True)


def combine_pose_hota(results: Sequence[PoseHotaResult]) -> PoseHotaResult:
    """Several sequences as PoseTrack21's kit combines them: counts summed, association scores and LocA weighted by
    TP, detection scores and HOTA recomputed, column by column (the total column included)."""
    if not results:
        raise MetricError("no sequences to combine")
    tp, fn, fp, ass_a, ass_re, ass_pr, loc = combined_counts(results)
    return _final(tp, fn, fp, ass_a, ass_re, ass_pr, loc, average=False)
