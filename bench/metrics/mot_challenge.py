"""MOTChallenge 2D box evaluation as TrackEval 1.3.0 runs it (``trackeval/datasets/mot_challenge_2d_box.py`` with
the ``HOTA``, ``CLEAR`` and ``Identity`` metrics): the dataset's preprocessing, then the three metrics per
sequence, then sequences combined as each metric's ``combine_sequences`` does.

Preprocessing (``MotChallenge2DBox.get_preprocessed_seq_data``), per frame:

1. Box IoU between every GT row (all classes, zero-marked ones too) and every tracker row of the frame
   (:func:`bench.geometry.boxes.box_iou_xywh`'s and TrackEval's ``_calculate_box_ious``' arithmetic, bit for bit,
   computed for all the pairs of a sequence at once).
2. When the frame has GT and tracker rows: a Hungarian matching on the IoUs, pairs below ``0.5 - eps`` set to 0
   and matches of score ``<= eps`` dropped; tracker rows matched to a GT row of a distractor class are removed
   (2 person_on_vehicle, 7 static_person, 8 distractor, 12 reflection; MOT20 adds 6 non_mot_vehicle; MOT15 does
   no preprocessing at all).
3. Only GT rows of class 1 (pedestrian) that are not zero-marked are kept. A row is zero-marked when its 7th
   column (conf) truncated to an integer is 0 (TrackEval: ``time_data[:, 6].astype(int)``), so 0.4 is zero-marked
   and -1 or 1 are not.

The remaining IoUs are the similarity of every metric (CLEAR and Identity threshold 0.5). Frames with no row left
change no metric and are not materialised (a frame number of 10^9 costs nothing); the frame count is carried
separately. Ids are relabelled in sorted order by the metrics, as TrackEval does, so ties break the same way;
rows stay in file order within a frame (TrackEval's order too).

Where the GT has no class column (6 or 7 columns) every row is a pedestrian and nothing is a distractor; with no
conf column nothing is zero-marked (TrackEval refuses GT files of fewer than 8 columns).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from bench.core.errors import MetricError
from bench.metrics.hota import HotaResult, combine_hota, hota
from bench.metrics.tracking import (ClearMOT, IdentityScores, TrackFrame, _track_frames, clear_mot, combine_clear,
                                    combine_identity, identity_scores)

__all__ = ["MOT_CLASSES", "DISTRACTOR_CLASSES", "BENCHMARKS", "SUMMARY_FIELDS", "MotBoxes", "MotSequenceScores",
           "MAX_PAIRS", "MAX_FRAME_PAIRS", "mot_challenge_frames", "evaluate_mot_sequence", "combine_mot"]

# TrackEval's class_name_to_class_id of MotChallenge2DBox
MOT_CLASSES = {"pedestrian": 1, "person_on_vehicle": 2, "car": 3, "bicycle": 4, "motorbike": 5,
               "non_mot_vehicle": 6, "static_person": 7, "distractor": 8, "occluder": 9, "occluder_on_ground": 10,
               "occluder_full": 11, "reflection": 12, "crowd": 13}
DISTRACTOR_CLASSES = {"MOT17": (2, 7, 8, 12), "MOT16": (2, 7, 8, 12), "MOT20": (2, 7, 8, 12, 6), "MOT15": ()}
BENCHMARKS = tuple(DISTRACTOR_CLASSES)
# TrackEval's summary_fields of each metric, in its order (what it prints per sequence and combined)
SUMMARY_FIELDS = {
    "HOTA": ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA", "OWTA", "HOTA(0)", "LocA(0)",
             "HOTALocA(0)"),
    "CLEAR": ("MOTA", "MOTP", "MODA", "CLR_Re", "CLR_Pr", "MTR", "PTR", "MLR", "sMOTA", "CLR_TP", "CLR_FN", "CLR_FP",
              "IDSW", "MT", "PT", "ML", "Frag"),
    "Identity": ("IDF1", "IDR", "IDP", "IDTP", "IDFN", "IDFP"),
}
_PEDESTRIAN = 1
# Memory bounds (TrackEval holds the same IoU matrices, with no bound): GT x tracker box pairs of one sequence
# (MOTChallenge's most crowded, MOT20-05, has about 1.5e8) and of one frame (MOT20: about 1e5)
MAX_PAIRS, MAX_FRAME_PAIRS = 300_000_000, 1 << 22
_CHUNK_PAIRS = 1 << 21          # pairs whose IoUs are computed at once (bounded temporaries)
_EPS = np.finfo(float).eps


@dataclass(frozen=True, slots=True, eq=False)
class MotBoxes:
    """The rows of one MOTChallenge file (GT or tracker), in file order."""

    frames: np.ndarray       # (N,) int64, 1-based frame numbers
    ids: np.ndarray          # (N,) int64 track ids >= 0
    boxes: np.ndarray        # (N, 4) float x, y, w, h pixels (w, h >= 0)
    classes: np.ndarray      # (N,) int64 class ids (GT: 8th column, 1 where absent; tracker: unused, 1)
    zero_marked: np.ndarray  # (N,) bool: GT rows whose conf column truncates to 0 (False where absent / tracker)

    @classmethod
    def of(cls, frames, ids, boxes, classes=None, zero_marked=None) -> "MotBoxes":
        f = np.asarray(frames, dtype=np.int64).reshape(-1)
        n = len(f)
        return cls(f, np.asarray(ids, dtype=np.int64).reshape(n),
                   np.asarray(boxes, dtype=float).reshape(n, 4),
                   np.ones(n, np.int64) if classes is None else np.asarray(classes, dtype=np.int64).reshape(n),
                   np.zeros(n, bool) if zero_marked is None else np.asarray(zero_marked, dtype=bool).reshape(n))


def _corners(boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x0, y0, x1, y1)`` and area of each ``(x, y, w, h)`` row, as box_iou_xywh computes them."""
    c = np.concatenate([boxes[:, :2], boxes[:, :2] + boxes[:, 2:]], axis=1)
    return c, np.prod(c[:, 2:] - c[:, :2], axis=1)


def _pair_ious(gt_boxes: np.ndarray, res_boxes: np.ndarray, gi: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """IoU of the row pairs ``(gt_boxes[gi], res_boxes[hi])``: the operations of
    :func:`bench.geometry.boxes.box_iou_xywh` (TrackEval's ``_calculate_box_ious``) in the same order, so the same
    bits, for all the pairs of a sequence at once instead of one frame at a time."""
    (c1, area1), (c2, area2) = _corners(gt_boxes), _corners(res_boxes)
    b1, b2, area1, area2 = c1[gi], c2[hi], area1[gi], area2[hi]
    w = np.maximum(np.minimum(b1[:, 2], b2[:, 2]) - np.maximum(b1[:, 0], b2[:, 0]), 0)
    h = np.maximum(np.minimum(b1[:, 3], b2[:, 3]) - np.maximum(b1[:, 1], b2[:, 1]), 0)
    inter = w * h
    union = area1 + area2 - inter
    inter[(area1 <= _EPS) | (area2 <= _EPS) | (union <= _EPS)] = 0
    return inter / np.where(union <= _EPS, 1.0, union)


def _groups(frames: np.ndarray, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row indices ordered by frame (file order within a frame), and where each of ``keys`` starts and ends."""
    order = np.argsort(frames, kind="stable")
    sorted_frames = frames[order]
    return order, np.stack([np.searchsorted(sorted_frames, keys, "left"),
                            np.searchsorted(sorted_frames, keys, "right")])


def mot_challenge_frames(gt: MotBoxes, res: MotBoxes, *, benchmark: str = "MOT17") -> list[TrackFrame]:
    """The preprocessed frames of one sequence (see the module doc), only those with a GT or tracker row left."""
    if benchmark not in DISTRACTOR_CLASSES:
        raise MetricError(f"unknown MOTChallenge benchmark {benchmark!r} (known: {', '.join(BENCHMARKS)})")
    for boxes, what in ((gt, "GT"), (res, "tracker")):
        b = boxes.boxes
        if not np.isfinite(b).all() or (b[:, 2:] < 0).any():
            raise MetricError(f"{what} boxes: expected finite x, y, w, h with w, h >= 0")
    preproc = benchmark != "MOT15"
    is_distractor = np.isin(gt.classes, DISTRACTOR_CLASSES[benchmark]) if preproc else np.zeros(len(gt.ids), bool)
    evaluated = ~gt.zero_marked & (gt.classes == _PEDESTRIAN) if preproc else ~gt.zero_marked
    frames = np.union1d(gt.frames, res.frames)
    g_order, g_span = _groups(gt.frames, frames)
    h_order, h_span = _groups(res.frames, frames)
    n_g, n_h = g_span[1] - g_span[0], h_span[1] - h_span[0]
    n_pairs = n_g * n_h
    offset = np.concatenate([[0], np.cumsum(n_pairs)])
    if offset[-1] > MAX_PAIRS or n_pairs.max(initial=0) > MAX_FRAME_PAIRS:
        t = int(np.argmax(n_pairs))
        raise MetricError(f"too many boxes to compare: {offset[-1]:,} GT x tracker box pairs over the sequence's "
                          f"frames (at most {MAX_PAIRS:,}), frame {frames[t]} alone {n_g[t]:,} x {n_h[t]:,} (at most "
                          f"{MAX_FRAME_PAIRS:,} pairs)")
    n_distractors = np.concatenate([[0], np.cumsum(is_distractor[g_order])])
    has_distractor = n_distractors[g_span[1]] > n_distractors[g_span[0]]
    out: list[TrackFrame] = []
    # IoUs of every (GT row, tracker row) pair of a run of frames at once, row-major per frame, a bounded number of
    # pairs at a time: frame t's matrix is ious[offset[t] - base: offset[t + 1] - base].reshape(n_g[t], n_h[t])
    starts = np.unique(np.r_[0, np.searchsorted(offset, np.arange(0, offset[-1], _CHUNK_PAIRS), "right") - 1])
    for t0, t1 in zip(starts, [*starts[1:], len(frames)]):
        base = offset[t0]
        f_of_pair = np.repeat(np.arange(t0, t1), n_pairs[t0:t1])
        k = np.arange(offset[t1] - base) - (offset[f_of_pair] - base)
        cols = np.maximum(n_h[f_of_pair], 1)
        ious = _pair_ious(gt.boxes, res.boxes, g_order[g_span[0][f_of_pair] + k // cols],
                          h_order[h_span[0][f_of_pair] + k % cols])
        for t in range(t0, t1):
            g = g_order[g_span[0, t]:g_span[1, t]]
            h = h_order[h_span[0, t]:h_span[1, t]]
            sim = ious[offset[t] - base:offset[t + 1] - base].reshape(len(g), len(h))
            tr_keep = slice(None)
            if has_distractor[t] and len(h):      # without a distractor the matching can remove nothing
                score = sim.copy()
                score[score < 0.5 - _EPS] = 0
                rows, match = linear_sum_assignment(-score)
                ok = score[rows, match] > 0 + _EPS
                remove = match[ok][is_distractor[g[rows[ok]]]]
                if len(remove):
                    tr_keep = np.ones(len(h), bool)
                    tr_keep[remove] = False
            keep = evaluated[g]
            g_ids, h_ids = gt.ids[g[keep]], res.ids[h[tr_keep]]
            if len(g_ids) or len(h_ids):
                out.append(TrackFrame(g_ids, h_ids, sim[keep][:, tr_keep]))
    return out


@dataclass(frozen=True, slots=True, eq=False)
class MotSequenceScores:
    """CLEAR, Identity and HOTA of one sequence or of combined sequences."""

    clear: ClearMOT
    identity: IdentityScores
    hota: HotaResult
    combined: bool = False

    def summary(self) -> dict[str, float | int]:
        """TrackEval's summary fields in its order (HOTA, CLEAR, Identity), then ``CLR_F1`` and ``Frames``: ratios
        in percent (``100 x`` the value; for HOTA's curves the mean over the 19 alphas: what TrackEval prints and
        writes to its summary file), counts as integers."""
        h = self.hota.summary()
        c, i = self.clear, self.identity
        n_ids = c.mt + c.pt + c.ml
        # TrackEval's CLEAR returns early (MLR = 1, MTR = PTR = 0) for a sequence without GT or tracker rows
        early = not self.combined and (c.tp + c.fp == 0 or c.tp + c.fn == 0)
        pct = {**{k: h[k] for k in SUMMARY_FIELDS["HOTA"]},
               "MOTA": c.mota, "MOTP": c.motp, "MODA": c.moda, "CLR_Re": c.recall, "CLR_Pr": c.precision,
               "MTR": 0.0 if early else c.mt / max(1.0, n_ids), "PTR": 0.0 if early else c.pt / max(1.0, n_ids),
               "MLR": 1.0 if early else c.ml / max(1.0, n_ids), "sMOTA": c.smota, "CLR_F1": c.f1,
               "IDF1": i.idf1, "IDR": i.idr, "IDP": i.idp}
        counts = {"CLR_TP": c.tp, "CLR_FN": c.fn, "CLR_FP": c.fp, "IDSW": c.idsw, "MT": c.mt, "PT": c.pt,
                  "ML": c.ml, "Frag": c.frag, "IDTP": i.idtp, "IDFN": i.idfn, "IDFP": i.idfp, "Frames": c.frames}
        keys = [k for fields in SUMMARY_FIELDS.values() for k in fields] + ["CLR_F1", "Frames"]
        return {k: 100 * float(pct[k]) if k in pct else int(counts[k]) for k in keys}


def evaluate_mot_sequence(frames: Sequence[TrackFrame], num_frames: int | None = None) -> MotSequenceScores:
    """CLEAR (threshold 0.5), Identity (0.5) and HOTA (IoU) of one preprocessed sequence; ``num_frames`` is its
    length (TrackEval's ``CLR_Frames``; default: the number of frames given)."""
    frames = _track_frames(frames)          # checked once for the three metrics
    c = clear_mot(frames, threshold=0.5)
    if num_frames is not None:
        # TrackEval's early return for a sequence without GT or tracker rows leaves CLR_Frames at 0
        c = replace(c, frames=0 if (c.tp + c.fp == 0 or c.tp + c.fn == 0) else int(num_frames))
    return MotSequenceScores(c, identity_scores(frames, threshold=0.5), hota(frames))


def combine_mot(results: Sequence[MotSequenceScores]) -> MotSequenceScores:
    """Sequences as TrackEval's ``combine_sequences``: CLEAR and Identity counts summed (ratios recomputed), HOTA
    as :func:`bench.metrics.hota.combine_hota` (counts summed, association and LocA weighted by TP)."""
    if not results:
        raise MetricError("combine_mot: expected at least one sequence result, got none")
    return MotSequenceScores(combine_clear([r.clear for r in results]),
                             combine_identity([r.identity for r in results]),
                             combine_hota([r.hota for r in results]), combined=True)
