"""The subject's bounding box per frame, for the background filtering of paper 002 section 4.1 (Table 4).

The paper takes the box from its body-part segmentation; the harness has no segmenter, so the box comes from
the first source the episode has, in this order:

1. ``Episode.boxes[:, 0]`` (person 0 is the subject), pixels x, y, w, h;
2. ``Episode.joints2d[:, 0]``: the extent of the visible joints;
3. ``Episode.joints3d`` projected with the episode's pinhole camera ``Episode.camera`` (world -> OpenCV
   camera; the simulated datasets' adapters carry the camera their videos were rendered with).

Joint extents (2-3) are enlarged by ``margin`` of the box size on every side (joints are limb centres, the
body reaches beyond them). Frames where the box is unknown take the nearest known frame's box.
"""

from __future__ import annotations

import numpy as np

from bench.core.errors import MethodError
from bench.core.types import Episode

__all__ = ["subject_boxes", "inside_box"]


def _from_points(uv: np.ndarray, ok: np.ndarray, margin: float) -> np.ndarray:
    """Boxes (T, 4) x, y, w, h of points uv (T, J, 2) where ok (T, J); NaN rows where no point is ok."""
    u = np.where(ok, uv[..., 0], np.nan)
    v = np.where(ok, uv[..., 1], np.nan)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            x0, x1 = np.nanmin(u, 1), np.nanmax(u, 1)
            y0, y1 = np.nanmin(v, 1), np.nanmax(v, 1)
    w, h = x1 - x0, y1 - y0
    return np.stack([x0 - margin * w, y0 - margin * h, w * (1 + 2 * margin), h * (1 + 2 * margin)], axis=1)


def _fill(boxes: np.ndarray) -> np.ndarray:
    ok = np.isfinite(boxes).all(1)
    if not ok.any():
        return boxes
    idx = np.arange(len(boxes))
    nearest = np.flatnonzero(ok)[np.clip(np.searchsorted(np.flatnonzero(ok), idx), 0, ok.sum() - 1)]
    prev = np.flatnonzero(ok)[np.clip(np.searchsorted(np.flatnonzero(ok), idx) - 1, 0, ok.sum() - 1)]
    pick = np.where(np.abs(prev - idx) <= np.abs(nearest - idx), prev, nearest)
    return np.where(ok[:, None], boxes, boxes[pick])


def subject_boxes(ep: Episode, margin: float = 0.15) -> tuple[np.ndarray, str]:
    """The subject's box per frame (T, 4) x, y, w, h pixels of the original video, and which source gave it."""
    if ep.boxes is not None and len(ep.boxes):
        return _fill(np.asarray(ep.boxes, np.float64)[:, 0]), "boxes"
    if ep.joints2d is not None and len(ep.joints2d):
        j = np.asarray(ep.joints2d, np.float64)[:, 0]                     # (T, J, 3)
        ok = np.isfinite(j[..., :2]).all(-1) & (j[..., 2] > 0)
        return _fill(_from_points(j[..., :2], ok, margin)), "joints2d"
    if ep.joints3d is not None:
        cam = ep.camera
        if cam is not None:
            K, R, t = (np.asarray(a, np.float64) for a in (cam.K, cam.R, cam.t))
            pc = np.asarray(ep.joints3d, np.float64) @ R.T + t                # (T, J, 3) camera frame
            z = pc[..., 2]
            with np.errstate(all="ignore"):
                uv = np.stack([K[0, 0] * pc[..., 0] / z + K[0, 2], K[1, 1] * pc[..., 1] / z + K[1, 2]], -1)
            ok = np.isfinite(uv).all(-1) & (z > 0.05)
            src = "joints3d+camera"
            return _fill(_from_points(uv, ok, margin)), src
    raise MethodError(f"bbox_filter needs the subject's box: episode {ep.id!r} of {ep.dataset!r} has no boxes, "
                      f"no joints2d and no joints3d with a camera (Episode.camera)")


def inside_box(points: np.ndarray, start: np.ndarray, boxes: np.ndarray, frame_step: int = 1) -> np.ndarray:
    """Whether each trajectory lies in the subject's box: at least half its points inside the box of their frame.

    points: (N, L + 1, 2) pixels; start: (N,) original frame of the first point; boxes: (T, 4) x, y, w, h.
    Point k is at original frame ``start + k * frame_step`` (clipped to the last box). NaN boxes count inside.
    """
    if len(points) == 0:
        return np.zeros(0, bool)
    n, m = points.shape[:2]
    frames = np.clip(start[:, None] + np.arange(m)[None, :] * frame_step, 0, len(boxes) - 1)   # (N, L + 1)
    b = boxes[frames]                                                                            # (N, L + 1, 4)
    x, y = points[..., 0], points[..., 1]
    with np.errstate(invalid="ignore"):
        ins = (x >= b[..., 0]) & (x <= b[..., 0] + b[..., 2]) & (y >= b[..., 1]) & (y <= b[..., 1] + b[..., 3])
    ins |= ~np.isfinite(b).all(-1)
    return ins.mean(1) >= 0.5
