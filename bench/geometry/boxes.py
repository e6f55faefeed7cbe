"""Boxes in pixels as ``(x, y, w, h)``: their pairwise overlap."""

from __future__ import annotations

import numpy as np

from bench.core.arrays import as_float_array
from bench.core.errors import MetricError

__all__ = ["box_iou_xywh"]

_EPS = np.finfo(float).eps


def box_iou_xywh(boxes1: np.ndarray, boxes2: np.ndarray) -> np.ndarray:
    """IoU of every pair of ``(x, y, w, h)`` pixel boxes, ``(G, 4) x (H, 4) -> (G, H)`` in [0, 1].

    As TrackEval ``_BaseDataset._calculate_box_ious``: a pair involving an empty box scores 0.

    >>> box_iou_xywh(np.array([[0, 0, 2, 2]]), np.array([[1, 0, 2, 2], [5, 5, 1, 1]])).round(4).tolist()
    [[0.3333, 0.0]]
    """
    out = []
    for name, b in (("boxes1", boxes1), ("boxes2", boxes2)):
        a = as_float_array(b, name).reshape(-1, 4) if np.size(b) == 0 else as_float_array(b, name)
        if a.ndim != 2 or a.shape[1] != 4:
            raise MetricError(f"{name}: expected boxes of shape (N, 4) as x, y, w, h, got {a.shape}")
        if not np.isfinite(a).all():
            raise MetricError(f"{name}: boxes contain non-finite values")
        if (a[:, 2:] < 0).any():
            raise MetricError(f"{name}: expected widths and heights >= 0, found {a[:, 2:].min():g}")
        out.append(np.concatenate([a[:, :2], a[:, :2] + a[:, 2:]], axis=1))  # x0, y0, x1, y1
    b1, b2 = out
    lo = np.maximum(b1[:, None, :2], b2[None, :, :2])
    hi = np.minimum(b1[:, None, 2:], b2[None, :, 2:])
    inter = np.prod(np.maximum(hi - lo, 0), axis=-1)
    area1, area2 = np.prod(b1[:, 2:] - b1[:, :2], axis=1), np.prod(b2[:, 2:] - b2[:, :2], axis=1)
    union = area1[:, None] + area2[None, :] - inter
    inter[area1 <= _EPS, :] = 0
    inter[:, area2 <= _EPS] = 0
    inter[union <= _EPS] = 0
    return inter / np.where(union <= _EPS, 1.0, union)
