"""Tracking metrics (reference metrics.md b.5, b.6).

* CLEAR MOT (MOTA, MOTP, MODA, sMOTA, IDSW, Frag, MT/PT/ML) exactly as TrackEval ``trackeval/metrics/clear.py``,
  and IDF1/IDP/IDR as TrackEval ``trackeval/metrics/identity.py``, on :class:`TrackFrame` sequences.
* Per-joint MOTA at PCKh 0.5 as PoseTrack ``poseval/evaluateTracking.py`` (with py-motmetrics' accumulator
  semantics), on :class:`PoseFrame` sequences.

Per-action tracking accuracy, the pose-curve fit rate and DTW are in :mod:`bench.metrics.curves`.

Similarities are in [0, 1] (IoU of boxes, OKS of poses, ...); image coordinates in pixels. ``T`` frames,
``G`` ground-truth and ``H`` tracker (or ``P`` predicted) persons in a frame, ``J`` joints.

Kept as one module: CLEAR MOT, the identity metrics and PoseTrack's per-joint MOTA share one matching and
accumulation path and are checked together against TrackEval and motmetrics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from bench.core.errors import MetricError
from bench.core.arrays import as_float_array
from bench.metrics.base import Metric

__all__ = [
    "TrackFrame", "ClearMOT", "IdentityScores", "clear_mot", "identity_scores",
    "combine_clear", "combine_identity", "mota", "idf1",
    "PoseFrame", "PoseTrackingResult", "head_size_xywh", "pose_tracking_mota", "pose_mota",
    "CLEAR_MOTA", "MOTP", "IDENTITY_F1", "POSE_MOTA",
]

_EPS = np.finfo(float).eps


# ---------------------------------------------------------------------------------------------------------------
# Input: one TrackFrame per frame


@dataclass(frozen=True, slots=True, eq=False)
class TrackFrame:
    """The persons of one frame and how similar each ground-truth/tracker pair is.

    A sequence is ``list[TrackFrame]`` in time order; plain ``(gt_ids, tr_ids, sim)`` tuples are accepted too.
    Ids are any integers, unique within a frame and stable across frames (they need not be contiguous).
    """

    gt_ids: np.ndarray   # (G,) int ground-truth track ids in this frame
    tr_ids: np.ndarray   # (H,) int tracker track ids in this frame
    sim: np.ndarray      # (G, H) similarity in [0, 1]: IoU (box_iou_xywh), OKS, ...; finite


def _ids(x: object, what: str) -> np.ndarray:
    arr = np.asarray(x)
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.integer) or
                             (np.issubdtype(arr.dtype, np.floating) and np.all(arr == np.round(arr)))):
        raise MetricError(f"{what}: expected a 1-D array of integer ids, got dtype {arr.dtype} shape {arr.shape}")
    arr = arr.astype(np.int64)
    if arr.size > 1:
        srt = np.sort(arr)
        if (srt[1:] == srt[:-1]).any():
            raise MetricError(f"{what}: expected unique ids within a frame, got {arr.tolist()}")
    return arr


class _Checked(list):
    """Frames :func:`_track_frames` has validated; given to it again (a scorer computing several metrics of one
    sequence), they are handed back as they are instead of being checked once per metric."""


def _track_frames(frames: Iterable[TrackFrame | tuple]) -> list[TrackFrame]:
    if isinstance(frames, _Checked):
        return frames
    out = _Checked()
    for t, f in enumerate(frames):
        if isinstance(f, TrackFrame):
            g, h, s = f.gt_ids, f.tr_ids, f.sim
        elif isinstance(f, tuple) and len(f) == 3:
            g, h, s = f
        else:
            raise MetricError(f"frame {t}: expected a TrackFrame or a (gt_ids, tr_ids, sim) tuple, "
                              f"got {type(f).__name__}")
        g, h = _ids(g, f"frame {t} gt_ids"), _ids(h, f"frame {t} tr_ids")
        s = as_float_array(s, f"frame {t} sim")
        if s.size == 0 and len(g) * len(h) == 0:
            s = s.reshape(len(g), len(h))  # accept [] or np.zeros((0, 0)) for a frame with nobody to pair
        if s.shape != (len(g), len(h)):
            raise MetricError(f"frame {t}: expected sim of shape (G, H) = ({len(g)}, {len(h)}), got {s.shape}")
        if not np.isfinite(s).all():
            raise MetricError(f"frame {t}: sim contains {int((~np.isfinite(s)).sum())} NaN/inf values; "
                              f"use 0 for pairs that must not match")
        # the 1000 continuation bonus of CLEAR only dominates when similarities are at most 1
        if s.size and (s.min() < 0 or s.max() > 1):
            raise MetricError(f"frame {t}: expected similarities in [0, 1], found [{s.min():g}, {s.max():g}]")
        out.append(TrackFrame(g, h, s))
    return out


def _relabel(frames: list[TrackFrame]) -> tuple[list[np.ndarray], list[np.ndarray], int, int]:
    """Map ids to 0..n-1 in sorted order, as TrackEval's datasets do before the metrics see them."""
    def remap(seqs: list[np.ndarray]) -> tuple[list[np.ndarray], int]:
        uniq = np.unique(np.concatenate(seqs)) if seqs else np.zeros(0, dtype=np.int64)
        return [np.searchsorted(uniq, s) for s in seqs], len(uniq)

    gt, n_gt = remap([f.gt_ids for f in frames])
    tr, n_tr = remap([f.tr_ids for f in frames])
    return gt, tr, n_gt, n_tr


# ---------------------------------------------------------------------------------------------------------------
# CLEAR MOT and identity (TrackEval)


@dataclass(frozen=True, slots=True)
class ClearMOT:
    """CLEAR MOT scores of one sequence (or combined sequences). Ratios are fractions, not percent."""

    mota: float       # (TP - FP - IDSW) / max(1, GT)
    motp: float       # mean similarity of the TPs (higher is better; py-motmetrics reports 1 - this for IoU)
    moda: float       # (TP - FP) / max(1, GT)
    smota: float      # (sum sim - FP - IDSW) / max(1, GT)
    recall: float
    precision: float
    f1: float
    tp: int
    fn: int
    fp: int
    idsw: int
    frag: int
    mt: int           # GT ids tracked in > 80 % of their frames
    pt: int           # tracked in >= 20 % and <= 80 %
    ml: int           # tracked in < 20 %
    motp_sum: float   # sum of TP similarities (what combine_clear adds up)
    frames: int


def _clear_from_counts(tp: int, fn: int, fp: int, idsw: int, frag: int, mt: int, pt: int, ml: int,
                       motp_sum: float, frames: int) -> ClearMOT:
    gt = max(1.0, tp + fn)
    return ClearMOT(mota=(tp - fp - idsw) / gt, motp=motp_sum / max(1.0, tp), moda=(tp - fp) / gt,
                    smota=(motp_sum - fp - idsw) / gt, recall=tp / gt, precision=tp / max(1.0, tp + fp),
                    f1=tp / max(1.0, tp + 0.5 * fn + 0.5 * fp), tp=tp, fn=fn, fp=fp, idsw=idsw, frag=frag,
                    mt=mt, pt=pt, ml=ml, motp_sum=motp_sum, frames=frames)


def clear_mot(frames: Sequence[TrackFrame | tuple], *, threshold: float = 0.5) -> ClearMOT:
    """CLEAR MOT of one sequence, as TrackEval ``CLEAR.eval_sequence`` (MOTChallenge numbers).

    Per frame: Hungarian on ``1000 * [tracker id == the GT's match in the previous frame] + sim`` (continuations
    first, MOTP second), pairs with ``sim < threshold - eps`` forbidden. An IDSW is a TP whose tracker id differs
    from the GT's **last** matched id, however many frames ago. TrackEval quirks kept on purpose (strict mode):
    a frame without GT or without tracker detections leaves the "previous frame" state untouched, and a sequence
    with no tracker (or no GT) detections at all scores MOTA = MOTP = MODA = 0.
    """
    fr = _track_frames(frames)
    gt_ids, tr_ids, n_gt, _ = _relabel(fr)
    n_gt_dets = sum(len(g) for g in gt_ids)
    n_tr_dets = sum(len(h) for h in tr_ids)
    if n_tr_dets == 0 or n_gt_dets == 0:  # TrackEval returns before computing the final fields
        return ClearMOT(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, tp=0, fn=n_gt_dets, fp=n_tr_dets, idsw=0, frag=0,
                        mt=0, pt=0, ml=n_gt, motp_sum=0.0, frames=len(fr))

    tp = fn = fp = idsw = 0
    motp_sum = 0.0
    gt_count, gt_matched, gt_frag = np.zeros(n_gt), np.zeros(n_gt), np.zeros(n_gt)
    prev_id = np.full(n_gt, np.nan)        # last matched tracker id, for IDSW
    prev_step_id = np.full(n_gt, np.nan)   # tracker id matched in the previous frame, for the matching bonus
    for g, h, f in zip(gt_ids, tr_ids, fr):
        if len(g) == 0:
            fp += len(h)
            continue
        if len(h) == 0:
            fn += len(g)
            gt_count[g] += 1
            continue
        score = 1000.0 * (h[None, :] == prev_step_id[g][:, None]) + f.sim
        score[f.sim < threshold - _EPS] = 0
        rows, cols = linear_sum_assignment(-score)
        ok = score[rows, cols] > _EPS
        rows, cols = rows[ok], cols[ok]
        mg, mh = g[rows], h[cols]
        last = prev_id[mg]
        idsw += int(np.sum(~np.isnan(last) & (mh != last)))
        gt_count[g] += 1
        gt_matched[mg] += 1
        was_untracked = np.isnan(prev_step_id)
        prev_id[mg] = mh
        prev_step_id[:] = np.nan
        prev_step_id[mg] = mh
        gt_frag += was_untracked & ~np.isnan(prev_step_id)  # a track (re)starts
        tp += len(mg)
        fn += len(g) - len(mg)
        fp += len(h) - len(mg)
        if len(mg):
            motp_sum += float(sum(f.sim[rows, cols]))  # python sum: same rounding as TrackEval
    seen = gt_count > 0
    ratio = gt_matched[seen] / gt_count[seen]
    mt = int(np.sum(ratio > 0.8))
    pt = int(np.sum(ratio >= 0.2)) - mt
    frag = int(np.sum(gt_frag[gt_frag > 0] - 1))
    return _clear_from_counts(tp, fn, fp, idsw, frag, mt, pt, n_gt - mt - pt, motp_sum, len(fr))


def combine_clear(results: Sequence[ClearMOT]) -> ClearMOT:
    """CLEAR over several sequences: counts summed, ratios recomputed (TrackEval ``combine_sequences``)."""
    if not results:
        raise MetricError("combine_clear: expected at least one sequence result, got none")
    s = {k: sum(getattr(r, k) for r in results)
         for k in ("tp", "fn", "fp", "idsw", "frag", "mt", "pt", "ml", "motp_sum", "frames")}
    return _clear_from_counts(**s)


@dataclass(frozen=True, slots=True)
class IdentityScores:
    """Identity scores (Ristani et al.) of one sequence or combined sequences; ratios are fractions."""

    idf1: float
    idp: float
    idr: float
    idtp: int
    idfn: int
    idfp: int


def _identity_from_counts(idtp: int, idfn: int, idfp: int) -> IdentityScores:
    return IdentityScores(idf1=idtp / max(1.0, idtp + 0.5 * idfp + 0.5 * idfn), idp=idtp / max(1.0, idtp + idfp),
                          idr=idtp / max(1.0, idtp + idfn), idtp=idtp, idfn=idfn, idfp=idfp)


def identity_scores(frames: Sequence[TrackFrame | tuple], *, threshold: float = 0.5) -> IdentityScores:
    """IDF1, IDP, IDR of one sequence, as TrackEval ``Identity.eval_sequence``.

    One global min-cost bipartite matching of whole GT and tracker trajectories; a pair of detections counts
    towards its trajectories' overlap when ``sim >= threshold`` (no eps here, unlike CLEAR — as in TrackEval).
    """
    fr = _track_frames(frames)
    gt_ids, tr_ids, n_gt, n_tr = _relabel(fr)
    n_gt_dets = sum(len(g) for g in gt_ids)
    n_tr_dets = sum(len(h) for h in tr_ids)
    if n_tr_dets == 0 or n_gt_dets == 0:
        return IdentityScores(0.0, 0.0, 0.0, idtp=0, idfn=n_gt_dets, idfp=n_tr_dets)
    overlap = np.zeros((n_gt, n_tr))
    gt_count, tr_count = np.zeros(n_gt), np.zeros(n_tr)
    for g, h, f in zip(gt_ids, tr_ids, fr):
        r, c = np.nonzero(f.sim >= threshold)
        np.add.at(overlap, (g[r], h[c]), 1)
        gt_count[g] += 1
        tr_count[h] += 1
    # (G + H) square cost: real ids against each other, each id against its own "unmatched" dummy (1e10 elsewhere)
    n = n_gt + n_tr
    fn_mat, fp_mat = np.zeros((n, n)), np.zeros((n, n))
    fn_mat[:n_gt, n_tr:] = 1e10
    fp_mat[n_gt:, :n_tr] = 1e10
    fn_mat[:n_gt, :n_tr] = gt_count[:, None] - overlap
    fn_mat[np.arange(n_gt), n_tr + np.arange(n_gt)] = gt_count
    fp_mat[:n_gt, :n_tr] = tr_count[None, :] - overlap
    fp_mat[n_gt + np.arange(n_tr), np.arange(n_tr)] = tr_count
    rows, cols = linear_sum_assignment(fn_mat + fp_mat)
    idfn = int(fn_mat[rows, cols].sum())
    idfp = int(fp_mat[rows, cols].sum())
    return _identity_from_counts(int(gt_count.sum()) - idfn, idfn, idfp)


def combine_identity(results: Sequence[IdentityScores]) -> IdentityScores:
    """Identity scores over several sequences: IDTP/IDFN/IDFP summed, ratios recomputed."""
    if not results:
        raise MetricError("combine_identity: expected at least one sequence result, got none")
    return _identity_from_counts(sum(r.idtp for r in results), sum(r.idfn for r in results),
                                 sum(r.idfp for r in results))


def mota(frames: Sequence[TrackFrame | tuple], *, threshold: float = 0.5) -> float:
    """CLEAR MOTA (fraction, may be negative) of one sequence; see :func:`clear_mot`."""
    return clear_mot(frames, threshold=threshold).mota


def motp(frames: Sequence[TrackFrame | tuple], *, threshold: float = 0.5) -> float:
    """CLEAR MOTP (mean TP similarity) of one sequence; see :func:`clear_mot`."""
    return clear_mot(frames, threshold=threshold).motp


def idf1(frames: Sequence[TrackFrame | tuple], *, threshold: float = 0.5) -> float:
    """IDF1 (fraction) of one sequence; see :func:`identity_scores`."""
    return identity_scores(frames, threshold=threshold).idf1


# ---------------------------------------------------------------------------------------------------------------
# Per-joint MOTA of pose tracking (PoseTrack poseval)


@dataclass(frozen=True, slots=True, eq=False)
class PoseFrame:
    """Ground-truth and predicted poses of one frame of one video, in pixels."""

    gt_ids: np.ndarray       # (G,) int GT track ids, unique in the frame
    gt_joints: np.ndarray    # (G, J, 2) x, y pixels; NaN where the joint is not annotated
    head_sizes: np.ndarray   # (G,) pixels, > 0: 0.6 x head-box diagonal (head_size_xywh)
    pred_ids: np.ndarray     # (P,) int predicted track ids, unique in the frame
    pred_joints: np.ndarray  # (P, J, 2) x, y pixels; NaN where the joint is not predicted


def head_size_xywh(bbox_head: np.ndarray) -> np.ndarray:
    """PoseTrack head size, ``(G, 4) x, y, w, h`` pixels (``bbox_head``) ``-> (G,)`` pixels: 0.6 x diagonal.

    >>> head_size_xywh(np.array([[10, 10, 30, 40]])).tolist()
    [30.0]
    """
    b = as_float_array(bbox_head, "bbox_head")
    if b.ndim != 2 or b.shape[1] != 4:
        raise MetricError(f"bbox_head: expected shape (G, 4) as x, y, w, h, got {b.shape}")
    if not np.isfinite(b).all() or (b[:, 2:] < 0).any():
        raise MetricError("bbox_head: expected finite boxes with widths and heights >= 0")
    return 0.6 * np.sqrt(b[:, 2] ** 2 + b[:, 3] ** 2)


@dataclass(frozen=True, slots=True, eq=False)
class PoseTrackingResult:
    """poseval's tracking table: per joint and "total" (the mean over joints of the per-joint values).

    MOTA, MOTP, precision and recall are in percent; NaN where a joint has no GT (MOTA, recall) or no
    detection at all (precision). ``pooled`` holds the same four numbers from counts summed over joints.
    """

    mota: np.ndarray             # (J,) %
    motp: np.ndarray             # (J,) %, 100 * (1 - mean head-normalised distance of the matches); 0 if none
    precision: np.ndarray        # (J,) %
    recall: np.ndarray           # (J,) %
    total: Mapping[str, float]   # {"mota", "motp", "precision", "recall"}: poseval's "total" column
    pooled: Mapping[str, float]  # same keys, from counts summed over joints
    num_misses: np.ndarray       # (J,) int
    num_switches: np.ndarray     # (J,) int
    num_false_positives: np.ndarray  # (J,) int
    num_objects: np.ndarray      # (J,) int, GT joint occurrences (placeholders included, see pose_tracking_mota)
    num_detections: np.ndarray   # (J,) int, matches + switches
    sum_dist: np.ndarray         # (J,) sum of head-normalised distances of matches and switches
    frame_matches: np.ndarray    # (T, J) int, matches that are not switches ("tracked correctly")
    frame_objects: np.ndarray    # (T, J) int, GT joints scored in the frame
    evaluated: np.ndarray        # (T,) bool, False for a frame poseval skips

    def frame_correct(self) -> np.ndarray:
        """``(T,)`` fraction of the frame's GT joints tracked correctly (matched, no switch); NaN where none."""
        obj = self.frame_objects.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(obj > 0, self.frame_matches.sum(axis=1) / obj, np.nan)

    def table(self, joint_names: Sequence[str] | None = None) -> dict[str, dict[str, float]]:
        """``{"mota": {joint: value, ..., "total": value}, "motp": ..., "precision": ..., "recall": ...}``."""
        names = list(joint_names) if joint_names is not None else [str(j) for j in range(len(self.mota))]
        if len(names) != len(self.mota):
            raise MetricError(f"expected {len(self.mota)} joint names, got {len(names)}")
        return {k: {**dict(zip(names, map(float, getattr(self, k)))), "total": self.total[k]}
                for k in ("mota", "motp", "precision", "recall")}


def _pose_frames(frames: Iterable[PoseFrame]) -> tuple[list[PoseFrame], int]:
    out, n_joints = [], None
    for t, f in enumerate(frames):
        if not isinstance(f, PoseFrame):
            raise MetricError(f"frame {t}: expected a PoseFrame, got {type(f).__name__}")
        g, p = _ids(f.gt_ids, f"frame {t} gt_ids"), _ids(f.pred_ids, f"frame {t} pred_ids")
        gj = as_float_array(f.gt_joints, f"frame {t} gt_joints")
        pj = as_float_array(f.pred_joints, f"frame {t} pred_joints")
        hs = as_float_array(f.head_sizes, f"frame {t} head_sizes").reshape(-1)
        for arr, ids, what in ((gj, g, "gt_joints"), (pj, p, "pred_joints")):
            if arr.size == 0 and len(ids) == 0:
                continue
            if arr.ndim != 3 or arr.shape[0] != len(ids) or arr.shape[2] != 2:
                raise MetricError(f"frame {t}: expected {what} of shape ({len(ids)}, J, 2), got {arr.shape}")
            if n_joints is None:
                n_joints = arr.shape[1]
            elif arr.shape[1] != n_joints:
                raise MetricError(f"frame {t}: expected {n_joints} joints in {what} as in earlier frames, "
                                  f"got {arr.shape[1]}")
            if np.isinf(arr).any():
                raise MetricError(f"frame {t}: {what} contain inf; use NaN for missing joints")
        if hs.shape != (len(g),):
            raise MetricError(f"frame {t}: expected head_sizes of shape ({len(g)},), got {hs.shape}")
        if not (np.isfinite(hs) & (hs > 0)).all():
            raise MetricError(f"frame {t}: expected finite head sizes > 0, got {hs[~(np.isfinite(hs) & (hs > 0))]}")
        out.append(PoseFrame(g, gj, hs, p, pj))
    if n_joints is None:
        raise MetricError("expected at least one frame with GT or predicted poses, got none")
    return out, n_joints


def _mm_finite_costs(d: np.ndarray) -> np.ndarray:
    """py-motmetrics ``lap.add_expensive_edges``: NaN costs replaced so that the same assignment comes out."""
    valid = np.isfinite(d)
    if valid.all():
        return d.copy()
    if not valid.any():
        return np.zeros_like(d)
    big = 2 * min(d.shape) * (np.abs(d[valid]).max() + 1) + 1
    return np.where(valid, d, big)


def _mm_update(m: dict[int, int], oids: np.ndarray, hids: np.ndarray,
               d: np.ndarray) -> tuple[int, int, int, int, float]:
    """One ``MOTAccumulator.update`` (max_switch_time = inf); ``m`` maps GT id -> last matched hyp id.

    Returns (matches, switches, misses, false positives, sum of matched distances).
    """
    o_done, h_done = np.zeros(len(oids), bool), np.zeros(len(hids), bool)
    matches = switches = 0
    sum_d = 0.0
    if len(oids) and len(hids):
        d = d.copy()
        for i, o in enumerate(oids.tolist()):  # 1. keep established pairs that are still allowed
            if o not in m:
                continue
            j = np.flatnonzero(~h_done & (hids == m[o]))
            if len(j) and np.isfinite(d[i, j[0]]):
                o_done[i] = h_done[j[0]] = True
                matches += 1
                sum_d += d[i, j[0]]
        d[o_done, :] = np.nan
        d[:, h_done] = np.nan
        rows, cols = linear_sum_assignment(_mm_finite_costs(d))  # 2. Hungarian on the rest
        for i, j in zip(rows.tolist(), cols.tolist()):
            if not np.isfinite(d[i, j]):
                continue
            o, h = int(oids[i]), int(hids[j])
            if o in m and m[o] != h:
                switches += 1
            else:
                matches += 1
            sum_d += d[i, j]
            o_done[i] = h_done[j] = True
            m[o] = h
    return matches, switches, int((~o_done).sum()), int((~h_done).sum()), sum_d


def _poseval_finals(miss, sw, fp, obj, det, sum_d) -> dict[str, np.ndarray]:
    """poseval ``computeMetrics``: percent, NaN where the denominator is 0, MOTP 0 without detections."""
    miss, sw, fp, obj, det, sum_d = (np.asarray(a, float) for a in (miss, sw, fp, obj, det, sum_d))
    n_obj = np.where(obj > 0, obj, np.nan)
    all_det = np.where(fp + det > 0, fp + det, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        return {"mota": 100 * (1 - (miss + sw + fp) / n_obj),
                "motp": np.where(det == 0, 0.0, 100 * (1 - sum_d / np.where(det == 0, 1, det))),
                "precision": 100 * det / all_det, "recall": 100 * det / n_obj}


def _nanmean(x: np.ndarray) -> float:
    x = x[~np.isnan(x)]
    return float(x.mean()) if x.size else float("nan")


def pose_tracking_mota(frames: Sequence[PoseFrame], *, threshold: float = 0.5, skip_last_frame: bool = True,
                       empty_frame_placeholder: bool = True) -> PoseTrackingResult:
    """Per-joint MOTA/MOTP/precision/recall of one video, as PoseTrack ``poseval/evaluateTracking.py``.

    One py-motmetrics-style accumulator per joint: the objects are the GT persons with that joint annotated, the
    hypotheses the predicted persons with that joint; a pair may match when its distance / head size is
    ``<= threshold`` (PCKh 0.5). Per frame, pairs matched before are kept when still allowed, the rest go to a
    Hungarian on the normalised distance; a match whose GT was last matched to another id is a switch.
    ``MOTA_j = 100 (1 - (misses + switches + FP) / objects)``; ``total`` is poseval's mean over joints.

    Strict poseval behaviour, each switchable: ``skip_last_frame`` — poseval drops the last frame of every
    sequence (``imgidxs[:-1]``); ``empty_frame_placeholder`` — a frame with no GT or no predicted person counts,
    for every joint, one placeholder miss and one placeholder FP instead of its real GT joints / predictions.
    Not reproduced: with py-motmetrics >= 1.2 poseval's ``events['D'].sum()`` also adds the distances of RAW
    events, which makes MOTP meaningless; MOTP here sums the distances of matches and switches, as intended
    with the py-motmetrics poseval was written for. poseval drops GT frames with no annotated person before
    evaluating; callers pass only annotated frames.
    """
    fr, n_j = _pose_frames(frames)
    n_t = len(fr)
    counts = np.zeros((5, n_t, n_j), dtype=np.int64)  # matches, switches, misses, fps, objects
    sum_d = np.zeros((n_t, n_j))
    state: list[dict[int, int]] = [{} for _ in range(n_j)]
    evaluated = np.ones(n_t, bool)
    if skip_last_frame:
        evaluated[-1] = False
    for t, f in enumerate(fr):
        if not evaluated[t]:
            continue
        if len(f.gt_ids) == 0 or len(f.pred_ids) == 0:
            if empty_frame_placeholder:
                counts[2:5, t, :] = 1  # poseval feeds GT id 0 vs pred id 0 at distance NaN
                continue
        has_gt = ~np.isnan(f.gt_joints).any(axis=-1) if len(f.gt_ids) else np.zeros((0, n_j), bool)  # (G, J)
        has_pr = ~np.isnan(f.pred_joints).any(axis=-1) if len(f.pred_ids) else np.zeros((0, n_j), bool)  # (P, J)
        if len(f.gt_ids) and len(f.pred_ids):
            diff = f.gt_joints[:, None] - f.pred_joints[None, :]                      # (G, P, J, 2)
            dist = np.sqrt((diff ** 2).sum(-1)) / f.head_sizes[:, None, None]          # (G, P, J)
            with np.errstate(invalid="ignore"):
                dist = np.where(dist <= threshold, dist, np.nan)
        for j in range(n_j):
            gi, pi = np.flatnonzero(has_gt[:, j]), np.flatnonzero(has_pr[:, j])
            d = dist[np.ix_(gi, pi, [j])][..., 0] if len(gi) and len(pi) else np.zeros((len(gi), len(pi)))
            mt, sw, ms, fp, s = _mm_update(state[j], f.gt_ids[gi], f.pred_ids[pi], d)
            counts[:, t, j] = mt, sw, ms, fp, len(gi)
            sum_d[t, j] = s
    mt, sw, ms, fp, obj = counts.sum(axis=1)
    det, sd = mt + sw, sum_d.sum(axis=0)
    per_joint = _poseval_finals(ms, sw, fp, obj, det, sd)
    pooled = {k: float(v) for k, v in _poseval_finals(ms.sum(), sw.sum(), fp.sum(), obj.sum(), det.sum(),
                                                      sd.sum()).items()}
    return PoseTrackingResult(**per_joint, total={k: _nanmean(v) for k, v in per_joint.items()}, pooled=pooled,
                              num_misses=ms, num_switches=sw, num_false_positives=fp, num_objects=obj,
                              num_detections=det, sum_dist=sd, frame_matches=counts[0], frame_objects=counts[4],
                              evaluated=evaluated)


def pose_mota(frames: Sequence[PoseFrame], **kwargs: object) -> float:
    """poseval's total MOTA in percent (mean of the per-joint MOTAs); see :func:`pose_tracking_mota`."""
    return pose_tracking_mota(frames, **kwargs).total["mota"]  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------------------------
# Registry entries

CLEAR_MOTA = Metric("clear_mota", "higher", "fraction", "CLEAR multiple object tracking accuracy (TrackEval)", mota,
                    reference="TrackEval trackeval/metrics/clear.py")
MOTP = Metric("motp", "higher", "similarity", "CLEAR mean similarity (IoU/OKS) of matched pairs (TrackEval)",
              motp, reference="TrackEval trackeval/metrics/clear.py")
IDENTITY_F1 = Metric("identity_f1", "higher", "fraction", "identity F1 of globally matched trajectories (TrackEval)",
                     idf1, reference="TrackEval trackeval/metrics/identity.py")
POSE_MOTA = Metric("pose_mota", "higher", "%", "PoseTrack per-joint MOTA at PCKh 0.5, mean over joints", pose_mota,
                   reference="poseval/evaluateTracking.py (py-motmetrics MOTAccumulator per joint)")
