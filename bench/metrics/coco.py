"""COCO keypoint AP/AR with OKS, reproducing pycocotools 2.0.11 ``COCOeval(iouType="keypoints")`` (metrics.md b.1).

Image coordinates and bounding boxes in pixels, areas in pixels². ``K`` keypoints per person, ``N`` ground-truth
annotations, ``M`` detections, ``I`` images. Everything is vectorised: OKS over all (detection, GT) pairs at once,
the greedy matching as a loop over detection rank (at most ``max_dets``) vectorised over images, area ranges and
OKS thresholds, and the accumulation with one global score sort.

Parity with pycocotools (tested to 1e-12 on all ten numbers; OKS values are bit-identical):

- ``ignore = iscrowd or num_keypoints == 0``; a user ``ignore`` field has no effect (pycocotools overwrites it).
- Per image, detections are sorted by score (stable: file order breaks ties) and cut to ``max_dets`` *before* OKS.
- Only GT keypoints with ``v > 0`` enter the OKS mean; a GT with none is measured to a box twice its bbox.
- Matching per threshold: a detection takes the not-yet-matched, non-ignored GT of highest OKS ``>= t`` (ties: the
  later GT in file order), else the same among ignored GTs; crowd GTs can be matched repeatedly; a detection matched
  to an ignored GT is ignored; an unmatched detection outside the area range is ignored.
- pycocotools marks "matched" by the GT's ``id``, so a detection matched to a GT with ``id == 0`` is scored as a
  false positive (and area-filtered as if unmatched). That is reproduced, not fixed.
- Accumulation: cumulative TP/FP over all images sorted by score (stable), precision made monotone, read at the 101
  recall points with ``searchsorted(..., 'left')``; -1 where an area range has no non-ignored GT.

Choices where pycocotools has no defined behaviour (it crashes or computes nonsense):

- A detection keypoint with a non-finite x or y counts as a miss: its term of the OKS mean is 0 (pycocotools would
  propagate NaN and then *match* the detection, since ``NaN < t`` is False). Its area ignores non-finite keypoints.
- No detections at all gives AP/AR 0 where there is GT (pycocotools' ``loadRes`` raises on an empty list).

Kept as one module: one algorithm (OKS, per-image matching, accumulation, the ten summary statistics) in the order
of pycocotools' COCOeval, for side-by-side reading.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np

from bench.core.errors import MetricError
from bench.metrics.base import Metric

__all__ = [
    "COCO_SIGMAS",
    "OKS_THRESHOLDS",
    "RECALL_THRESHOLDS",
    "AREA_RANGES",
    "CocoKeypointGT",
    "CocoKeypointDetections",
    "CocoKeypointStats",
    "compute_oks",
    "evaluate_keypoints",
    "COCO_KEYPOINT_METRICS",
]

# pycocotools Params.setKpParams. linspace, not arange: arange's points are slightly off (pycocotools' comment).
OKS_THRESHOLDS = np.linspace(.5, 0.95, int(np.round((0.95 - .5) / .05)) + 1, endpoint=True)   # (10,)
RECALL_THRESHOLDS = np.linspace(.0, 1.00, int(np.round((1.00 - .0) / .01)) + 1, endpoint=True)  # (101,)
COCO_SIGMAS = np.array([.26, .25, .25, .35, .35, .79, .79, .72, .72, .62, .62, 1.07, 1.07, .87, .87, .89, .89]) / 10.0
# all, medium, large in px² (keypoint evaluation has no "small": small people carry no keypoints).
AREA_RANGES = np.array([[0 ** 2, 1e5 ** 2], [32 ** 2, 96 ** 2], [96 ** 2, 1e5 ** 2]], dtype=np.float64)
AREA_LABELS = ("all", "medium", "large")
_EPS = np.spacing(1)  # pycocotools adds it to the area and to tp + fp


def _int_array(x: object, name: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(x)
    if arr.ndim != 1 or (arr.size and arr.dtype.kind not in "iub"):
        raise MetricError(f"{name}: expected a 1-D array of integers, got shape {arr.shape} dtype {arr.dtype}")
    if n is not None and arr.shape[0] != n:
        raise MetricError(f"{name}: expected {n} values (one per annotation), got {arr.shape[0]}")
    return arr.astype(np.int64)


def _float_array(x: object, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MetricError(f"{name}: expected an array of numbers, got {type(x).__name__} ({exc})") from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise MetricError(f"{name}: expected shape {want}, got {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class CocoKeypointGT:
    """Ground truth of one keypoint category, annotations in file order (the order breaks OKS ties).

    ``image_ids`` lists every image of the set, with or without annotations: images are what AP is averaged over
    (pycocotools evaluates ``sorted(cocoGt.getImgIds())``). ``area`` is the annotation's *segment* area, not the
    bbox area; NaN where the file has none (then only ``use_area=False`` can score it). ``num_keypoints`` is the
    stored field, not recounted from ``v``: pycocotools ignores a GT by the field.
    """

    image_ids: np.ndarray       # (I,) int64 ids of all images, sorted and unique after construction
    image_id: np.ndarray        # (N,) int64 image of each annotation
    ann_id: np.ndarray          # (N,) int64 annotation ids (id 0 has a pycocotools quirk, see module doc)
    keypoints: np.ndarray       # (N, K, 3) float64: x, y in px and visibility v in {0, 1, 2}
    bbox: np.ndarray            # (N, 4) float64: x, y, w, h in px
    area: np.ndarray            # (N,) float64 segment area in px², NaN where absent
    iscrowd: np.ndarray         # (N,) bool
    num_keypoints: np.ndarray   # (N,) int64 as stored
    category_id: int = 1

    def __post_init__(self) -> None:
        ids = np.sort(_int_array(self.image_ids, "image_ids"))
        first = np.ones(len(ids), dtype=bool)
        np.not_equal(ids[1:], ids[:-1], out=first[1:])
        ids = ids[first]                                # np.unique's result, without its import of numpy.ma
        object.__setattr__(self, "image_ids", ids)
        kp = _float_array(self.keypoints, "keypoints", (None, None, 3))
        n = kp.shape[0]
        object.__setattr__(self, "keypoints", kp)
        object.__setattr__(self, "image_id", _int_array(self.image_id, "image_id", n))
        object.__setattr__(self, "ann_id", _int_array(self.ann_id, "ann_id", n))
        object.__setattr__(self, "bbox", _float_array(self.bbox, "bbox", (n, 4)))
        object.__setattr__(self, "area", _float_array(self.area, "area", (n,)))
        object.__setattr__(self, "iscrowd", _int_array(self.iscrowd, "iscrowd", n) != 0)
        object.__setattr__(self, "num_keypoints", _int_array(self.num_keypoints, "num_keypoints", n))
        if not (np.isfinite(kp).all() and np.isfinite(self.bbox).all()):
            bad = int(np.flatnonzero(~(np.isfinite(kp).all(axis=(1, 2)) & np.isfinite(self.bbox).all(axis=1)))[0])
            raise MetricError(f"ground truth annotation {bad} (id {self.ann_id[bad]}) has non-finite keypoints or "
                              "bbox; GT must be finite")
        missing = ~np.isin(self.image_id, ids)
        if missing.any():
            bad = int(np.flatnonzero(missing)[0])
            raise MetricError(f"ground truth annotation {bad} (id {self.ann_id[bad]}) is on image "
                              f"{self.image_id[bad]}, which is not in image_ids")

    @property
    def num_joints(self) -> int:
        return int(self.keypoints.shape[1])


@dataclass(frozen=True, eq=False)
class CocoKeypointDetections:
    """Detections (results) in file order: the order breaks score ties, as pycocotools' stable sort does.

    ``area`` (px²) decides only whether an *unmatched* detection is ignored in the medium/large ranges. When not
    given it is what pycocotools' ``loadRes`` computes for keypoint results, the extent of the keypoints
    ``(max x - min x) * (max y - min y)`` over all K keypoints (zeros included), skipping non-finite ones (0 when
    none is finite). ``loadRes`` uses ``bbox_w * bbox_h`` instead when the results carry a bbox: pass that here.
    """

    image_id: np.ndarray        # (M,) int64
    keypoints: np.ndarray       # (M, K, 3) or (M, K, 2) float64 px; a third column (scores, v) is not used
    score: np.ndarray           # (M,) float64, finite
    area: np.ndarray | None = None  # (M,) float64 px²

    def __post_init__(self) -> None:
        kp = _float_array(self.keypoints, "detection keypoints", (None, None, None))
        if kp.shape[-1] not in (2, 3):
            raise MetricError(f"detection keypoints: expected shape (M, K, 3) or (M, K, 2), got {kp.shape}")
        m = kp.shape[0]
        xy = np.ascontiguousarray(kp[..., :2])
        object.__setattr__(self, "keypoints", xy)
        object.__setattr__(self, "image_id", _int_array(self.image_id, "detection image_id", m))
        score = _float_array(self.score, "detection score", (m,))
        if not np.isfinite(score).all():
            raise MetricError(f"detection {int(np.flatnonzero(~np.isfinite(score))[0])} has a non-finite score; "
                              "scores order detections and must be finite")
        object.__setattr__(self, "score", score)
        if self.area is None:
            # per coordinate as (2, M, K) rows: reductions along the contiguous last axis
            rows = np.ascontiguousarray(np.moveaxis(xy, -1, 0))
            fin = np.isfinite(rows)
            if fin.all():
                lo = rows.min(axis=2, initial=np.inf)                          # (2, M)
                hi = rows.max(axis=2, initial=-np.inf)
            else:
                lo = np.where(fin, rows, np.inf).min(axis=2, initial=np.inf)
                hi = np.where(fin, rows, -np.inf).max(axis=2, initial=-np.inf)
            ext = hi - lo
            area = np.where(np.isfinite(ext).all(axis=0), ext[0] * ext[1], 0.0)
        else:
            area = _float_array(self.area, "detection area", (m,))
        object.__setattr__(self, "area", area)

    @property
    def num_joints(self) -> int:
        return int(self.keypoints.shape[1])


_STAT_FIELDS = ("AP", "AP50", "AP75", "APm", "APl", "AR", "AR50", "AR75", "ARm", "ARl")


@dataclass(frozen=True)
class CocoKeypointStats:
    """The ten numbers of pycocotools' ``summarize()`` for keypoints (fractions in [0, 1]; -1 where no GT)."""

    AP: float    # AP @ OKS 0.50:0.95, area all, maxDets 20
    AP50: float
    AP75: float
    APm: float   # medium: 32² < area < 96² px²
    APl: float   # large: area > 96² px²
    AR: float
    AR50: float
    AR75: float
    ARm: float
    ARl: float

    def as_dict(self) -> dict[str, float]:
        """The ten numbers keyed by name, in pycocotools' ``stats`` order."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    def as_array(self) -> np.ndarray:
        """``(10,)`` float64, the same order as pycocotools' ``COCOeval.stats``."""
        return np.array([getattr(self, f) for f in _STAT_FIELDS], dtype=np.float64)


def _check_sigmas(sigmas: Sequence[float] | np.ndarray | None, k: int) -> np.ndarray:
    if sigmas is None:
        if k != len(COCO_SIGMAS):
            raise MetricError(f"skeleton has {k} keypoints; the default COCO sigmas are for 17: pass sigmas= "
                              f"with {k} values")
        return COCO_SIGMAS
    s = np.asarray(sigmas, dtype=np.float64)
    if s.shape != (k,):
        raise MetricError(f"expected {k} OKS sigmas (one per keypoint), got shape {s.shape}")
    if not (np.isfinite(s).all() and (s > 0).all()):
        raise MetricError(f"OKS sigmas must be finite and positive, got {s.tolist()}")
    return s


def _pairwise_sum(x: np.ndarray) -> np.ndarray:
    """Row sums of ``x`` ``(P, n)`` with numpy's own pairwise summation order, so each equals ``np.sum(x[p])``.

    pycocotools sums each OKS over a 1-D array of the visible keypoints; summing the same numbers in any other
    order can differ in the last bit, and a last-bit difference can flip an ``oks >= t`` or a tie between GTs.
    This is numpy's ``pairwise_sum`` (``loops_utils.h.src``): sequential below 8, eight accumulators up to 128,
    halves (cut at a multiple of 8) above.
    """
    p, n = x.shape
    if n < 8:
        res = np.full(p, -0.0)
        for i in range(n):
            res = res + x[:, i]
        return res
    if n <= 128:
        r = x[:, :8].copy()
        stop = n - n % 8
        for i in range(8, stop, 8):
            r += x[:, i:i + 8]
        res = ((r[:, 0] + r[:, 1]) + (r[:, 2] + r[:, 3])) + ((r[:, 4] + r[:, 5]) + (r[:, 6] + r[:, 7]))
        for i in range(stop, n):
            res = res + x[:, i]
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise_sum(x[:, :n2]) + _pairwise_sum(x[:, n2:])


def _oks_pairs(det_xy: np.ndarray, gt_kp: np.ndarray, gt_bbox: np.ndarray, gt_area: np.ndarray,
               det_of: np.ndarray, gt_of: np.ndarray, variances: np.ndarray) -> np.ndarray:
    """OKS of the pairs ``(det_of[p], gt_of[p])``, ``(P,)``, with pycocotools' arithmetic step for step.

    ``det_xy`` (M, K, 2) px, ``gt_kp`` (N, K, 3), ``gt_bbox`` (N, 4), ``gt_area`` (N,) px² (the OKS scale s²),
    ``variances`` (K,) = (2σ)².
    """
    k = gt_kp.shape[1]
    vis = gt_kp[:, :, 2] > 0                                   # (N, K)
    k1 = vis.sum(axis=1)                                       # (N,)
    xd = np.ascontiguousarray(det_xy[:, :, 0])[det_of]         # (P, K), row gathers of contiguous copies
    yd = np.ascontiguousarray(det_xy[:, :, 1])[det_of]
    dx = xd - np.ascontiguousarray(gt_kp[:, :, 0])[gt_of]
    dy = yd - np.ascontiguousarray(gt_kp[:, :, 1])[gt_of]
    box = k1[gt_of] == 0
    if box.any():
        # A GT without labelled keypoints: distance to the box [x - w, x + 2w] x [y - h, y + 2h].
        b = gt_bbox[gt_of[box]]
        x0 = (b[:, 0] - b[:, 2])[:, None]
        x1 = (b[:, 0] + b[:, 2] * 2)[:, None]
        y0 = (b[:, 1] - b[:, 3])[:, None]
        y1 = (b[:, 1] + b[:, 3] * 2)[:, None]
        xb, yb = xd[box], yd[box]
        dx[box] = np.maximum(0.0, x0 - xb) + np.maximum(0.0, xb - x1)
        dy[box] = np.maximum(0.0, y0 - yb) + np.maximum(0.0, yb - y1)
    # e = (dx**2 + dy**2) / vars / (area + eps) / 2 in pycocotools' order, in place (same roundings).
    with np.errstate(invalid="ignore", over="ignore"):
        e = np.multiply(dx, dx, out=dx)
        e += np.multiply(dy, dy, out=dy)
        e /= variances
        e /= (gt_area + _EPS)[gt_of][:, None]
        e /= 2
        terms = np.exp(np.negative(e, out=e), out=e)
    # A non-finite detection keypoint is a miss (term 0), never NaN: see the module docstring.
    if not np.isfinite(det_xy).all():
        terms[~(np.isfinite(xd) & np.isfinite(yd))] = 0.0
    # Move each GT's visible keypoints to the front, in keypoint order, then sum the first k1 (K when none is
    # visible) exactly as np.sum does over pycocotools' e[vg > 0].
    order = np.argsort(~vis, axis=1, kind="stable")            # (N, K)
    n_used = np.where(k1 > 0, k1, k)[gt_of]                    # (P,)
    packed = np.take_along_axis(terms, order[gt_of], axis=1)
    if k <= 128:
        packed[np.arange(k) >= n_used[:, None]] = 0.0           # the invisible ones, now at the back
        return _pairwise_sum_prefix(packed, n_used) / n_used
    oks = np.empty(len(gt_of))
    for n in np.unique(n_used):
        rows = n_used == n
        oks[rows] = _pairwise_sum(packed[rows, :n]) / n
    return oks


def _pairwise_sum_prefix(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``np.sum(x[p, :n[p]])`` for every row, bit for bit, for ``x`` (P, K <= 128) whose entries past ``n`` are 0.

    The per-row branch of numpy's pairwise sum (sequential below 8; else 8 accumulators over the first
    ``n - n % 8`` values, then the rest added in order) done for all rows at once: adding an exact 0 changes
    nothing, so masking the entries a row's branch does not use gives that row's own sum.
    """
    p, k = x.shape
    seq = np.full(p, -0.0)
    for i in range(min(k, 7)):                                  # n < 8: x[:, n:] is 0
        seq += x[:, i]
    if k < 8:
        return seq
    n8 = n - n % 8
    r = x[:, :8].copy()
    for i in range(8, k):
        r[:, i % 8] += np.where(i < n8, x[:, i], 0.0)
    res = ((r[:, 0] + r[:, 1]) + (r[:, 2] + r[:, 3])) + ((r[:, 4] + r[:, 5]) + (r[:, 6] + r[:, 7]))
    for i in range(8, k):
        res += np.where(i >= n8, x[:, i], 0.0)                  # the tail; 0 past n
    return np.where(n < 8, seq, res)


def compute_oks(det_keypoints: np.ndarray, gt_keypoints: np.ndarray, gt_area: np.ndarray,
                gt_bbox: np.ndarray | None = None, *, sigmas: Sequence[float] | np.ndarray | None = None
                ) -> np.ndarray:
    """Object keypoint similarity of every detection with every GT of one image, ``(D, G)`` in [0, 1].

    ``det_keypoints`` (D, K, 2|3) px; ``gt_keypoints`` (G, K, 3) px with visibility; ``gt_area`` (G,) px², the
    OKS scale s² (the segment area in COCO); ``gt_bbox`` (G, 4) x, y, w, h px, needed only for GTs without
    labelled keypoints (distance to twice the box). ``sigmas`` (K,), default COCO's 17.
    ``OKS = mean over v > 0 of exp(-d² / (2 s² (2σ)²))``, the arithmetic of pycocotools ``computeOks``.
    Unlike pycocotools this does not sort or truncate the detections: that is the caller's protocol.
    """
    d = _float_array(det_keypoints, "det_keypoints", (None, None, None))
    g = _float_array(gt_keypoints, "gt_keypoints", (None, None, 3))
    if d.shape[-1] not in (2, 3) or d.shape[1] != g.shape[1]:
        raise MetricError(f"expected det_keypoints (D, {g.shape[1]}, 2|3) for gt_keypoints {g.shape}, "
                          f"got {d.shape}")
    n_g = g.shape[0]
    area = _float_array(gt_area, "gt_area", (n_g,))
    box = np.zeros((n_g, 4)) if gt_bbox is None else _float_array(gt_bbox, "gt_bbox", (n_g, 4))
    if gt_bbox is None and (g[:, :, 2] > 0).sum(axis=1).min(initial=1) == 0:
        raise MetricError("a GT has no labelled keypoints (all v = 0): its OKS needs gt_bbox")
    var = (_check_sigmas(sigmas, g.shape[1]) * 2) ** 2
    n_d = d.shape[0]
    det_of = np.repeat(np.arange(n_d), n_g)
    gt_of = np.tile(np.arange(n_g), n_d)
    xy = np.ascontiguousarray(d[..., :2])
    return _oks_pairs(xy, g, box, area, det_of, gt_of, var).reshape(n_d, n_g)


def _any_last(x: np.ndarray) -> np.ndarray:
    """``x.any(axis=-1)``; an OR of the columns when there are few (numpy reduces a short last axis slowly)."""
    if x.shape[-1] > 16:
        return x.any(axis=-1)
    r = x[..., 0].copy()
    for j in range(1, x.shape[-1]):
        r |= x[..., j]
    return r


def _segment_starts(sorted_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For keys sorted ascending: the rank of each element within its run of equal keys, and the run lengths."""
    n = len(sorted_keys)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    new = np.empty(n, bool)
    new[0] = True
    new[1:] = sorted_keys[1:] != sorted_keys[:-1]
    starts = np.flatnonzero(new)
    run = np.cumsum(new) - 1
    rank = np.arange(n) - starts[run]
    return rank, np.diff(np.append(starts, n))


def evaluate_keypoints(gt: CocoKeypointGT, dets: CocoKeypointDetections, *,
                       sigmas: Sequence[float] | np.ndarray | None = None, use_area: bool = True,
                       max_dets: int = 20) -> CocoKeypointStats:
    """COCO keypoint AP/AR of ``dets`` against ``gt``, the ten numbers of pycocotools 2.0.11 (see module doc).

    ``sigmas``: (K,) OKS sigmas; default COCO's 17 (any other K must pass its own, e.g. from a Skeleton).
    ``use_area=False``: for sets without a segment area (CrowdPose, AIC, own data), the OKS scale s² is
    ``bbox_w * bbox_h * 0.53`` as in xtcocotools/faster-coco-eval ``use_area=False``; the medium/large split then
    uses the stored area where there is one, else that same substitute. Opt-in: on COCO it changes the numbers.
    ``max_dets``: detections kept per image (highest scores) before anything else; COCO keypoints use 20.
    """
    k = gt.num_joints
    if dets.num_joints != k:
        raise MetricError(f"detections have {dets.num_joints} keypoints, ground truth has {k}")
    if int(max_dets) < 1:
        raise MetricError(f"max_dets must be a positive integer, got {max_dets}")
    variances = (_check_sigmas(sigmas, k) * 2) ** 2
    bbox_area = gt.bbox[:, 3] * gt.bbox[:, 2] * 0.53   # xtcocotools' order of operations
    if use_area:
        if np.isnan(gt.area).any():
            bad = int(np.flatnonzero(np.isnan(gt.area))[0])
            raise MetricError(f"ground truth annotation {bad} (id {gt.ann_id[bad]}) has no area; OKS needs the "
                              "segment area (or pass use_area=False to use bbox_w * bbox_h * 0.53)")
        scale = range_area = gt.area
    else:
        scale = bbox_area
        range_area = np.where(np.isnan(gt.area), bbox_area, gt.area)

    image_ids = gt.image_ids
    n_img = len(image_ids)
    d_img = np.searchsorted(image_ids, dets.image_id)
    unknown = ~np.isin(dets.image_id, image_ids)
    if unknown.any():
        bad = int(np.flatnonzero(unknown)[0])
        raise MetricError(f"detection {bad} is on image {dets.image_id[bad]}, which has no entry in the ground "
                          "truth's images")
    g_img = np.searchsorted(image_ids, gt.image_id)

    # --- detections: per image by score (stable), the best max_dets only, before any OKS (as pycocotools).
    order = np.lexsort((np.arange(len(d_img)), -dets.score, d_img))
    rank, _ = _segment_starts(d_img[order])
    keep = order[rank < max_dets]
    rank = rank[rank < max_dets]
    k_img = d_img[keep]                                        # image index of each kept detection, sorted
    work_imgs, k_slot = np.unique(k_img, return_inverse=True)  # images with >= 1 kept detection
    n_w = len(work_imgs)
    n_d = int(rank.max()) + 1 if len(rank) else 0

    # --- ground truth: per image in file order; ignore flags per area range.
    g_order = np.lexsort((np.arange(len(g_img)), g_img))
    g_rank, _ = _segment_starts(g_img[g_order])
    base_ignore = gt.iscrowd | (gt.num_keypoints == 0)
    out_rng = (range_area[None, :] < AREA_RANGES[:, :1]) | (range_area[None, :] > AREA_RANGES[:, 1:])
    gt_ignore = base_ignore[None, :] | out_rng                 # (A, N)
    npig = (~gt_ignore).sum(axis=1)                            # (A,) non-ignored GTs over all images

    n_a, n_t = len(AREA_RANGES), len(OKS_THRESHOLDS)
    # Working-set slot of each GT (-1: its image has no detections, so it only counts in npig).
    slot_of_img = np.full(n_img, -1, np.int64)
    slot_of_img[work_imgs] = np.arange(n_w)
    g_slot = slot_of_img[g_img[g_order]]
    in_w = g_slot >= 0
    n_g = int(g_rank[in_w].max()) + 1 if in_w.any() else 0

    d_ig_area = (dets.area[keep][None, :] < AREA_RANGES[:, :1]) | (dets.area[keep][None, :] > AREA_RANGES[:, 1:])
    det_out = np.zeros((n_a, n_w, n_d), bool)
    det_out[:, k_slot, rank] = d_ig_area
    det_valid = np.zeros((n_w, n_d), bool)
    det_valid[k_slot, rank] = True

    dt_match = np.zeros((n_a, n_t, n_w, n_d), bool)     # matched to some GT
    dt_match_ig = np.zeros_like(dt_match)               # ... and that GT is ignored
    dt_match_id0 = np.zeros_like(dt_match)              # ... and that GT's id is 0 (pycocotools quirk)
    if n_g and n_d:
        gi = g_order[in_w]                                     # GT annotation index per working slot entry
        # GT columns hold the file order reversed, so that np.argmax (first maximum) picks the *last* GT of
        # highest OKS, as pycocotools' scan does (it replaces its match on ties: ``oks < best`` skips).
        gs, gc = g_slot[in_w], n_g - 1 - g_rank[in_w]
        g_valid = np.zeros((n_w, n_g), bool)
        g_valid[gs, gc] = True
        g_crowd = np.zeros((n_w, n_g), bool)
        g_crowd[gs, gc] = gt.iscrowd[gi]
        g_ig = np.zeros((n_a, n_w, n_g), bool)
        g_ig[:, gs, gc] = gt_ignore[:, gi]
        g_id0 = np.zeros((n_w, n_g), bool)
        g_id0[gs, gc] = gt.ann_id[gi] == 0

        # OKS of all (kept detection, GT of the same image) pairs. GTs of a working image are contiguous in gi.
        per_slot = np.bincount(gs, minlength=n_w)              # GTs per working image
        first_gt = np.concatenate(([0], np.cumsum(per_slot)))[:-1]
        n_pairs = per_slot[k_slot]                             # pairs per kept detection
        det_rep = np.repeat(np.arange(len(keep)), n_pairs)
        pair_start = np.concatenate(([0], np.cumsum(n_pairs)))[:-1]
        gt_pos = first_gt[k_slot[det_rep]] + np.arange(len(det_rep)) - np.repeat(pair_start, n_pairs)
        oks = np.full((n_w, n_d, n_g), -1.0)                   # -1: no such pair, below every threshold
        oks[k_slot[det_rep], rank[det_rep], gc[gt_pos]] = _oks_pairs(
            dets.keypoints, gt.keypoints, gt.bbox, scale, keep[det_rep], gi[gt_pos], variances)

        thr = OKS_THRESHOLDS[:, None, None]
        blocked = np.zeros((n_a, n_t, n_w, n_g), bool)        # matched non-crowd GTs (crowds stay matchable)
        g_ig4 = g_ig[:, None]                                  # (A, 1, W, G)
        cols = np.arange(n_g)
        any_id0 = bool(g_id0.any())
        for d in range(n_d):
            o = oks[:, d, :]                                   # (W, G)
            cand = ((o[None] >= thr) & g_valid)[None] & ~blocked   # (A, T, W, G)
            regular = cand & ~g_ig4
            # A non-ignored GT wins over any ignored one: pycocotools sorts GTs ignored-last and stops its scan
            # at the first ignored GT once it holds a regular match. Without a regular candidate, every
            # candidate is an ignored GT.
            sel = np.where(_any_last(regular)[..., None], regular, cand)
            j = np.argmax(np.where(sel, o, -np.inf), axis=-1)  # (A, T, W)
            ok = _any_last(cand) & det_valid[:, d]
            # One-hot of the chosen GT: dense boolean ops beat scattering through index arrays here.
            hit = (j[..., None] == cols) & ok[..., None]     # (A, T, W, G)
            blocked |= hit & ~g_crowd
            dt_match[..., d] = ok
            dt_match_ig[..., d] = _any_last(hit & g_ig4)
            if any_id0:
                dt_match_id0[..., d] = _any_last(hit & g_id0)

    # --- per-detection outcome, pycocotools' dtm (GT id, 0 = none) and dtIg.
    dtm = dt_match & ~dt_match_id0
    dt_ig = (dt_match & dt_match_ig) | (~dtm & det_out[:, None])
    flat = det_valid.reshape(-1)                               # row-major = image order, then score rank
    tps = (dtm & ~dt_ig).reshape(n_a, n_t, -1)[:, :, flat]
    fps = (~dtm & ~dt_ig).reshape(n_a, n_t, -1)[:, :, flat]
    scores = np.zeros((n_w, n_d))
    scores[k_slot, rank] = dets.score[keep]
    inds = np.argsort(-scores.reshape(-1)[flat], kind="mergesort")
    tp_sum = np.cumsum(tps[:, :, inds], axis=-1).astype(float)  # (A, T, D_total)
    fp_sum = np.cumsum(fps[:, :, inds], axis=-1).astype(float)

    n_r = len(RECALL_THRESHOLDS)
    precision = -np.ones((n_t, n_r, n_a))
    recall = -np.ones((n_t, n_a))
    nd = tp_sum.shape[-1]
    for a in range(n_a):
        if npig[a] == 0:
            continue                                           # no GT in this range: -1 stays
        n_pos = int(npig[a])
        tp, fp = tp_sum[a], fp_sum[a]                           # (T, nd)
        pr = tp / (fp + tp + _EPS)
        recall[:, a] = tp[:, -1] / n_pos if nd else 0.0
        pr = np.maximum.accumulate(pr[:, ::-1], axis=1)[:, ::-1]  # monotone non-increasing from the right
        # searchsorted(rc, recThrs, 'left') with rc = tp / npig: first index whose count reaches the least
        # count c with c / npig >= r (the same float division, so the same comparisons).
        need = np.searchsorted(np.arange(n_pos + 1, dtype=float) / n_pos, RECALL_THRESHOLDS, side="left")
        for t in range(n_t):
            idx = np.searchsorted(tp[t], need, side="left")
            reach = idx < nd
            q = np.zeros(n_r)
            q[reach] = pr[t, idx[reach]]                       # unreachable recall points stay 0
            precision[t, :, a] = q

    def mean_valid(s: np.ndarray) -> float:
        s = s[s > -1]
        return -1.0 if len(s) == 0 else float(np.mean(s))

    t50 = np.where(.5 == OKS_THRESHOLDS)[0]
    t75 = np.where(.75 == OKS_THRESHOLDS)[0]
    ap = [mean_valid(np.ascontiguousarray(precision[:, :, a])) for a in range(n_a)]
    ar = [mean_valid(recall[:, a].copy()) for a in range(n_a)]
    return CocoKeypointStats(
        AP=ap[0], AP50=mean_valid(precision[t50, :, 0]), AP75=mean_valid(precision[t75, :, 0]),
        APm=ap[1], APl=ap[2],
        AR=ar[0], AR50=mean_valid(recall[t50, 0]), AR75=mean_valid(recall[t75, 0]),
        ARm=ar[1], ARl=ar[2],
    )


def _stat(field: str):
    def fn(gt: CocoKeypointGT, dets: CocoKeypointDetections, **kwargs: object) -> float:
        return float(getattr(evaluate_keypoints(gt, dets, **kwargs), field))  # type: ignore[arg-type]
    fn.__name__ = f"coco_keypoint_{field.lower()}"
    fn.__doc__ = f"pycocotools keypoint {field} of ``dets`` against ``gt`` (see :func:`evaluate_keypoints`)."
    return fn


_WHAT = {"AP": "AP, OKS 0.50:0.95", "AP50": "AP at OKS 0.50", "AP75": "AP at OKS 0.75",
         "APm": "AP, medium persons (32²-96² px²)", "APl": "AP, large persons (> 96² px²)", "AR": "AR, OKS 0.50:0.95",
         "AR50": "AR at OKS 0.50", "AR75": "AR at OKS 0.75", "ARm": "AR, medium persons", "ARl": "AR, large persons"}
# Registry entries: oks_ap, oks_ap50, ..., oks_arl, as the keypoints2d task reports them (top-down in GT boxes).
COCO_KEYPOINT_METRICS: tuple[Metric, ...] = tuple(
    Metric(f"oks_{f.lower()}", "higher", "fraction",
           f"COCO keypoint {_WHAT[f]}, maxDets 20 (pycocotools 2.0.11 parity), GT person boxes", _stat(f),
           reference=f"pycocotools 2.0.11 COCOeval(iouType='keypoints').stats[{i}]")
    for i, f in enumerate(_STAT_FIELDS)
)
