"""PoseTrack 2018 evaluation: per-joint AP and per-joint MOTA/MOTP/precision/recall, ported from poseval.

Reference: ``leonid-pishchulin/poseval`` (master, the py3 + PyPI-motmetrics version that reads the 2018 JSON via
``convert.py``): ``eval_helpers.py`` (``load_data_dir``, ``cleanupData``, ``removeIgnoredPoints``,
``getHeadSize``, ``assignGTmulti``, ``computeRPC``, ``VOCap``, ``getCum``; ``printTable`` is :func:`bench.report.score.format_text`), ``evaluateAP.py``
(``computeMetrics``) and ``evaluateTracking.py`` (``computeMetrics`` with one py-motmetrics ``MOTAccumulator``
per joint). Each function here names the poseval function it ports. This module works on arrays; the files are
read by :mod:`bench.io.posetrack_json`.

Joints: poseval's 15 (``Joint()``), in its order :data:`JOINTS` (right_ankle ... left_wrist, head_bottom
("neck"), nose, head_top); the 2018 files' ``left_ear`` / ``right_ear`` are not evaluated. The printed columns
are :data:`GROUPS` (``getCum``): Head = mean of head_top, neck, nose; the others the mean of left and right.

poseval's rules, kept as they are (quirks included):

- Frames (``cleanupData``): a GT frame with no person annotation is dropped with its prediction frame, whatever
  ``is_labeled`` says; frames are paired with prediction frames by position in the file.
- A keypoint is absent only when it is exactly ``[0, 0, 0]`` (``convert.Person.to_old``); ``v = 0`` with other
  coordinates is a present point, in GT and predictions alike.
- Ignore regions (``removeIgnoredPoints``): in a frame with GT ignore polygons, every GT and predicted point
  strictly inside one (shapely ``Polygon.contains``: the boundary is outside) is removed, then every person left
  with no point is removed (in that frame only: elsewhere persons without points stay). Frames emptied of GT
  this way stay, as frames without GT.
- Head size (``getHeadSize``): ``0.6 * ||(x2, y2) - (x1, y1)||`` of the GT head box, ``x2 = x + w``.
- Matching for AP (``assignGTmulti``): distance / head size ``<= 0.5`` (inclusive) is a correct joint;
  ``PCKh[p, g]`` = correct joints / annotated GT joints; each prediction keeps only its best GT (first on ties);
  each GT then takes the prediction with the highest remaining PCKh (first on ties), none when that is 0. Not
  greedy by score, and a prediction whose best GT went to another prediction is unmatched (it does not fall
  back to its second-best GT). Every predicted joint is a detection with its score (``-9999`` when the file
  has none, ``MIN_SCORE``), positive iff its person is matched and that joint is within 0.5 head sizes.
- AP per joint (``evaluateAP.computeMetrics``, ``computeRPC``, ``VOCap``): detections of all frames of all
  sequences sorted by score descending (``argsort()[::-1]``; ties: later detection first, numpy's order for
  small arrays, see :func:`compute_rpc`), VOC AP (all-point interpolation). A joint with no detection has AP,
  precision and recall 0; a joint with detections but no GT has AP and recall NaN. Total = mean over non-NaN
  joints; a group (Head ...) is a plain mean, NaN if one of its joints is NaN.
- Tracking (``evaluateTracking.computeMetrics``): per sequence, per joint, the GT persons annotating the joint
  are objects, the predicted persons with the joint hypotheses; a pair may match when its distance / head size
  ``<= 0.5`` (all pairs, not the AP assignment); py-motmetrics' accumulator (keep previous pairs, then
  Hungarian, switch when a GT's last hypothesis changes: :func:`bench.metrics.tracking._mm_update`).
  The **last frame of every sequence is not evaluated** (``imgidxs[:-1]``). A frame with no GT person or no
  predicted person counts, for every joint, one miss, one false positive and one object (poseval feeds a
  placeholder ``[0]`` vs ``[0]`` at distance NaN) instead of its real joints. Counts are summed over sequences,
  then ``MOTA = 100 (1 - (misses + switches + FP) / objects)``, ``MOTP = 100 (1 - sum d / detections)`` (0
  without detections), ``precision = 100 det / (det + FP)``, ``recall = 100 det / objects`` per joint (NaN
  where the denominator is 0); Total = mean over non-NaN joints.

Where this differs from running poseval (documented, deliberate):

- A sequence with one evaluated frame makes poseval raise ``IndexError`` (``imgidxs[0, 0]`` of an empty array
  after dropping the last frame); here it adds no tracking events and is listed in
  :attr:`PoseTrackEval.untracked_sequences`.
- MOTP: with py-motmetrics >= 1.2 (what poseval's ``setup.py`` asks for) ``acc.events['D'].sum()`` also adds
  the distances of RAW (and TRANSFER/ASCEND/MIGRATE) events, so the number poseval prints is not a mean match
  distance. Here ``sum d`` is over matches and switches, as with the py-motmetrics poseval was written for.
- Ignore polygons are tested with the even-odd rule (identical to shapely for simple polygons); a polygon with
  1 or 2 points (shapely raises) is refused by the reader; an empty one contains nothing.
- Score ties in arrays of 17 or more detections: numpy's default argsort is not stable there, so poseval's tie
  order is platform-defined; here it is always "later first" (a stable sort reversed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from bench.core.errors import MetricError
from bench.metrics.tracking import _mm_update, _poseval_finals

__all__ = [
    "JOINTS", "JOINT_LABELS", "GROUPS", "MIN_SCORE", "DIST_THRESH", "PTFrame", "PoseTrackEval",
    "head_size", "points_inside", "remove_ignored_points", "cleanup_data", "assign_gt_multi", "compute_rpc",
    "voc_ap", "ap_metrics", "tracking_metrics", "evaluate", "get_cum", "APUnit", "ap_unit", "ap_over",
    "sequence_tracking_counts",
]

# poseval eval_helpers.Joint(): index -> name (head_bottom is poseval's "neck")
JOINTS = ("right_ankle", "right_knee", "right_hip", "left_hip", "left_knee", "left_ankle", "right_wrist",
          "right_elbow", "right_shoulder", "left_shoulder", "left_elbow", "left_wrist", "head_bottom", "nose",
          "head_top")
JOINT_LABELS = tuple("neck" if j == "head_bottom" else j for j in JOINTS)
# getCum: column -> joint indices
GROUPS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("Head", (14, 12, 13)), ("Shou", (8, 9)), ("Elb", (7, 10)), ("Wri", (6, 11)), ("Hip", (2, 3)),
    ("Knee", (1, 4)), ("Ankl", (0, 5)))
MIN_SCORE = -9999.0   # eval_helpers.MIN_SCORE: score of a predicted joint without one
DIST_THRESH = 0.5     # evaluateAP / evaluateTracking distThresh
N_JOINTS = len(JOINTS)


@dataclass(frozen=True, slots=True, eq=False)
class PTFrame:
    """One frame: GT and predicted persons in poseval's 15-joint order, pixels; NaN where a point is absent."""

    gt_xy: np.ndarray       # (G, 15, 2)
    gt_head: np.ndarray     # (G,) head size (head_size of bbox_head)
    gt_ids: np.ndarray      # (G,) int track ids
    pr_xy: np.ndarray       # (P, 15, 2)
    pr_scores: np.ndarray   # (P, 15) joint scores (MIN_SCORE where the file has none)
    pr_ids: np.ndarray      # (P,) int track ids
    ignore: tuple[np.ndarray, ...] = ()   # GT ignore polygons, each (K, 2)


@dataclass(frozen=True, slots=True, eq=False)
class PoseTrackEval:
    """poseval's numbers. Arrays are ``(16,)``: the 15 joints of :data:`JOINTS` then the total; percent."""

    ap: np.ndarray
    ap_precision: np.ndarray
    ap_recall: np.ndarray
    mota: np.ndarray
    motp: np.ndarray
    precision: np.ndarray
    recall: np.ndarray
    counts: Mapping[str, np.ndarray]      # (15,) int per joint: misses, switches, false_positives, objects,
    #                                       detections; sum_dist float
    n_frames: int                         # frames evaluated for AP (after cleanup_data)
    n_tracked_frames: int                 # frames fed to the accumulators
    untracked_sequences: tuple[str, ...] = field(default=())   # sequences with a single evaluated frame


def head_size(bbox_head: np.ndarray) -> np.ndarray:
    """``getHeadSize(x1, y1, x2, y2)`` of ``(N, 4)`` xywh head boxes: ``0.6 * ||(x + w, y + h) - (x, y)||``."""
    b = np.asarray(bbox_head, dtype=np.float64).reshape(-1, 4)
    return 0.6 * np.hypot((b[:, 0] + b[:, 2]) - b[:, 0], (b[:, 1] + b[:, 3]) - b[:, 1])


def points_inside(xy: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """``(N, 2)`` points -> ``(N,)`` bool: strictly inside the polygon ``(K, 2)`` (shapely ``Polygon.contains``
    for a simple polygon: points on the boundary are not inside; even-odd rule). NaN points are outside."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    poly = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
    if len(poly) < 3 or not len(xy):
        return np.zeros(len(xy), bool)
    x, y = xy[:, :1], xy[:, 1:]
    x1, y1 = poly[None, :, 0], poly[None, :, 1]
    x2, y2 = np.roll(poly[:, 0], -1)[None], np.roll(poly[:, 1], -1)[None]
    with np.errstate(invalid="ignore", divide="ignore"):
        crosses = (y1 > y) != (y2 > y)
        x_at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside = (crosses & (x < x_at)).sum(axis=1) % 2 == 1
        cross = (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1)
        on_edge = ((cross == 0) & (x >= np.minimum(x1, x2)) & (x <= np.maximum(x1, x2))
                   & (y >= np.minimum(y1, y2)) & (y <= np.maximum(y1, y2))).any(axis=1)
    return inside & ~on_edge & np.isfinite(xy).all(axis=1)


def _drop_ignored(xy: np.ndarray, polys: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``removeIgnoredPointsRects``: points inside a polygon set to NaN; keep mask of persons with points left."""
    if not len(xy):
        return xy, np.zeros(0, bool)
    flat = xy.reshape(-1, 2)
    hit = np.zeros(len(flat), bool)
    for poly in polys:
        hit |= points_inside(flat, poly)
    out = flat.copy()
    out[hit] = np.nan
    out = out.reshape(xy.shape)
    return out, ~np.isnan(out[..., 0]).all(axis=1)


def remove_ignored_points(frame: PTFrame) -> PTFrame:
    """``removeIgnoredPoints`` for one frame: applied only where the frame has ignore polygons."""
    if not frame.ignore:
        return frame
    gxy, gk = _drop_ignored(frame.gt_xy, frame.ignore)
    pxy, pk = _drop_ignored(frame.pr_xy, frame.ignore)
    return PTFrame(gxy[gk], frame.gt_head[gk], frame.gt_ids[gk], pxy[pk], frame.pr_scores[pk], frame.pr_ids[pk],
                   frame.ignore)


def cleanup_data(frames: Sequence[PTFrame]) -> list[PTFrame]:
    """``cleanupData``: drop frames with no GT person (and their predictions)."""
    return [f for f in frames if len(f.gt_ids)]


@dataclass(frozen=True, slots=True, eq=False)
class _Assigned:
    has_pr: np.ndarray     # (P, J)
    labels: np.ndarray     # (P, J) bool
    n_gt: np.ndarray       # (J,) annotated GT joints
    dist: np.ndarray | None  # (P, G, J) head-normalised, inf where a joint is missing; None without GT or preds
    has_gt: np.ndarray     # (G, J)


def assign_gt_multi(frame: PTFrame, dist_thresh: float = DIST_THRESH) -> _Assigned:
    """``assignGTmulti`` for one frame: the labels of the predicted joints for AP, and the distances for MOT."""
    has_gt = ~np.isnan(frame.gt_xy[..., 0])             # (G, J)
    has_pr = ~np.isnan(frame.pr_xy[..., 0])             # (P, J)
    n_p, n_g = len(has_pr), len(has_gt)
    labels = np.zeros((n_p, N_JOINTS), bool)
    dist = None
    if n_p and n_g:
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.sqrt(((frame.gt_xy[None] - frame.pr_xy[:, None]) ** 2).sum(-1)) / frame.gt_head[None, :, None]
        dist = np.where(has_pr[:, None] & has_gt[None], d, np.inf)          # (P, G, J)
        match = dist <= dist_thresh
        n_gtp = has_gt.sum(axis=1)
        pck = match.sum(axis=2).astype(np.float64)
        pck = np.where(n_gtp[None] > 0, pck / np.maximum(n_gtp, 1)[None], pck)
        best = np.argmax(pck, axis=1)                                       # preserve best GT match only
        keep = np.zeros_like(pck)
        keep[np.arange(n_p), best] = pck[np.arange(n_p), best]
        pr_to_gt = np.argmax(keep, axis=0)
        pr_to_gt[keep.max(axis=0) == 0] = -1
        for g, p in enumerate(pr_to_gt.tolist()):
            if p >= 0:
                labels[p] = match[p, g]
    labels &= has_pr
    return _Assigned(has_pr, labels, has_gt.sum(axis=0), dist, has_gt)


def compute_rpc(scores: np.ndarray, labels: np.ndarray, total_pos: float) -> tuple[np.ndarray, np.ndarray]:
    """``computeRPC``: precision and recall after each detection, in descending score order.

    Order: ``np.argsort(scores)[::-1]`` with a stable sort, i.e. ties with the later detection first.
    """
    order = np.argsort(np.asarray(scores, dtype=np.float64), kind="stable")[::-1]
    tp = np.cumsum(np.asarray(labels)[order] == 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        recall = tp / np.float64(total_pos)
    precision = tp / np.arange(1, len(order) + 1)
    return precision, recall


def voc_ap(rec: np.ndarray, prec: np.ndarray) -> float:
    """``VOCap``: area under the monotone precision envelope, recall padded with 0 and 1."""
    mpre = np.concatenate([[0.0], prec, [0.0]])
    mrec = np.concatenate([[0.0], rec, [1.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    i = np.flatnonzero(mrec[1:] != mrec[:-1]) + 1
    return float(np.sum((mrec[i] - mrec[i - 1]) * mpre[i]))


def _nanmean(x: np.ndarray) -> float:
    x = x[~np.isnan(x)]
    return float(x.mean()) if x.size else float("nan")


def ap_metrics(scores: Sequence[np.ndarray], labels: Sequence[np.ndarray],
               n_gt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``evaluateAP.computeMetrics``: AP, precision, recall per joint (%) plus the total, each ``(16,)``."""
    ap, pre, rec = (np.zeros(N_JOINTS + 1) for _ in range(3))
    for j in range(N_JOINTS):
        if len(scores[j]):
            p, r = compute_rpc(scores[j], labels[j], n_gt[j])
            with np.errstate(invalid="ignore"):
                ap[j] = voc_ap(r, p) * 100
            pre[j], rec[j] = p[-1] * 100, r[-1] * 100
    for a in (ap, pre, rec):
        a[N_JOINTS] = _nanmean(a[:N_JOINTS])
    return ap, pre, rec


@dataclass(frozen=True, slots=True, eq=False)
class APUnit:
    """One sequence's part of ``evaluateAP``: per joint the scores and labels of its detections (frame order),
    and its annotated GT joints. AP over several sequences is :func:`ap_over` of their units, so a bootstrap
    over sequences reassigns nothing."""

    scores: tuple[np.ndarray, ...]   # per joint (D_j,)
    labels: tuple[np.ndarray, ...]   # per joint (D_j,) bool
    n_gt: np.ndarray                 # (15,)


def _ap_unit(assigned: Sequence[_Assigned], frames: Sequence[PTFrame]) -> APUnit:
    if not frames:
        empty = tuple(np.zeros(0) for _ in range(N_JOINTS))
        return APUnit(empty, tuple(np.zeros(0, bool) for _ in range(N_JOINTS)), np.zeros(N_JOINTS, np.int64))
    sc = np.concatenate([f.pr_scores.reshape(-1, N_JOINTS) for f in frames])
    hp = np.concatenate([a.has_pr.reshape(-1, N_JOINTS) for a in assigned])
    lb = np.concatenate([a.labels.reshape(-1, N_JOINTS) for a in assigned])
    return APUnit(tuple(sc[hp[:, j], j] for j in range(N_JOINTS)), tuple(lb[hp[:, j], j] for j in range(N_JOINTS)),
                  np.sum([a.n_gt for a in assigned], axis=0))


def ap_unit(frames: Sequence[PTFrame], dist_thresh: float = DIST_THRESH) -> APUnit:
    """One sequence's frames (file order) -> its :class:`APUnit`, after ``cleanupData`` and
    ``removeIgnoredPoints`` as :func:`evaluate` applies them."""
    kept = [remove_ignored_points(f) for f in cleanup_data(frames)]
    return _ap_unit([assign_gt_multi(f, dist_thresh) for f in kept], kept)


def ap_over(units: Sequence[APUnit]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """AP, precision, recall ``(16,)`` (:func:`ap_metrics`) of the sequences ``units`` pooled in that order
    (repeats allowed): the numbers :func:`evaluate` gives for those sequences."""
    if not units:
        raise MetricError("expected at least one sequence, got none")
    return ap_metrics([np.concatenate([u.scores[j] for u in units]) for j in range(N_JOINTS)],
                      [np.concatenate([u.labels[j] for u in units]) for j in range(N_JOINTS)],
                      np.sum([u.n_gt for u in units], axis=0))


def tracking_metrics(sequences: Sequence[Sequence[_Assigned | None]],
                     frames: Sequence[Sequence[PTFrame]],
                     dist_thresh: float = DIST_THRESH) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], int]:
    """``evaluateTracking.computeMetrics``: per sequence one accumulator per joint, the last frame skipped;
    counts summed over sequences. Returns (finals per joint + total, counts per joint, frames fed)."""
    miss, sw, fp, obj, det = (np.zeros(N_JOINTS, np.int64) for _ in range(5))
    sum_d = np.zeros(N_JOINTS)
    fed = 0
    for assigned, fr in zip(sequences, frames):
        state: list[dict[int, int]] = [{} for _ in range(N_JOINTS)]
        for a, f in zip(assigned[:-1], fr[:-1]):                 # imgidxs[:-1]
            fed += 1
            if a.dist is None:                                   # placeholder [0] vs [0] at NaN
                miss += 1
                fp += 1
                obj += 1
                continue
            for j in range(N_JOINTS):
                gi, pi = np.flatnonzero(a.has_gt[:, j]), np.flatnonzero(a.has_pr[:, j])
                d = a.dist[np.ix_(pi, gi, [j])][..., 0].T if len(gi) and len(pi) else np.zeros((len(gi), len(pi)))
                d = np.where(d <= dist_thresh, d, np.nan)
                mt, s, ms, f_p, sd = _mm_update(state[j], f.gt_ids[gi], f.pr_ids[pi], d)
                miss[j] += ms
                sw[j] += s
                fp[j] += f_p
                obj[j] += len(gi)
                det[j] += mt + s
                sum_d[j] += sd
    finals = _poseval_finals(miss, sw, fp, obj, det, sum_d)
    out = {k: np.append(v, _nanmean(v)) for k, v in finals.items()}
    counts = {"misses": miss, "switches": sw, "false_positives": fp, "objects": obj, "detections": det,
              "sum_dist": sum_d}
    return out, counts, fed


def sequence_tracking_counts(frames: Sequence[PTFrame],
                             dist_thresh: float = DIST_THRESH) -> dict[str, np.ndarray] | None:
    """One sequence's part of ``evaluateTracking`` (after ``cleanupData`` and ``removeIgnoredPoints``): the
    per-joint counts :func:`tracking_metrics` sums, ``(15,)`` each; None for a sequence with fewer than two
    evaluated frames (poseval raises there; :func:`evaluate` lists it as untracked)."""
    kept = [remove_ignored_points(f) for f in cleanup_data(frames)]
    if len(kept) < 2:
        return None
    return tracking_metrics([[assign_gt_multi(f, dist_thresh) for f in kept]], [kept], dist_thresh)[1]


def evaluate(sequences: Mapping[str, Sequence[PTFrame]], dist_thresh: float = DIST_THRESH) -> PoseTrackEval:
    """poseval ``evaluate.py -e -t`` on ``{sequence name: frames in file order}`` (``load_data_dir`` after
    reading: ``cleanupData`` then ``removeIgnoredPoints``, then ``evaluateAP`` and ``evaluateTracking``).

    AP pools the frames of all sequences in the mapping's order (which only matters for score ties).
    """
    if not sequences:
        raise MetricError("expected at least one sequence, got none")
    kept = {name: [remove_ignored_points(f) for f in cleanup_data(fr)] for name, fr in sequences.items()}
    assigned = {name: [assign_gt_multi(f, dist_thresh) for f in fr] for name, fr in kept.items()}
    ap, pre, rec = ap_over([_ap_unit(assigned[n], kept[n]) for n in kept])
    multi = [name for name in kept if len(kept[name]) >= 2]
    mot, counts, fed = tracking_metrics([assigned[n] for n in multi], [kept[n] for n in multi], dist_thresh)
    return PoseTrackEval(ap=ap, ap_precision=pre, ap_recall=rec, mota=mot["mota"], motp=mot["motp"],
                         precision=mot["precision"], recall=mot["recall"], counts=counts, n_frames=sum(len(fr) for fr in kept.values()),
                         n_tracked_frames=fed,
                         untracked_sequences=tuple(n for n in kept if len(kept[n]) == 1))


def get_cum(vals: np.ndarray) -> list[float]:
    """``getCum``: the seven column means (plain means: NaN if a joint is NaN) then ``vals[15:]``."""
    v = np.asarray(vals, dtype=np.float64).reshape(-1)
    with np.errstate(invalid="ignore"):
        return [float(v[list(idx)].mean()) for _, idx in GROUPS] + [float(x) for x in v[N_JOINTS:]]

