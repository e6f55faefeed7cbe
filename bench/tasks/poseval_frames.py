"""Episodes as poseval reads them: the arrays ``bench score posetrack`` builds from PoseTrack18 files, built from an
episode and a prediction, so the tasks that report PoseTrack's own numbers (keypoints2d's ``poseval_ap``,
tracking's ``mota_joint``) score exactly what the file scorer scores for the same annotations and results.

Per scored frame (``Episode.labelled``, every frame where it is missing): every annotated person (a
``track_ids`` slot ``>= 0``) is a GT person with its head box (poseval's ``getHeadSize``) and the frame's ignore
polygons (``meta["ignore_regions"]``); every predicted slot with a finite keypoint (and, where ids are given, an id
``>= 0``) is a predicted person, each keypoint scored by its keypoint score (poseval's ``-9999`` where NaN). A
point is absent only where it is not finite or exactly ``(0, 0, 0)`` (poseval's reading of the files), in GT and
predictions alike. Joints: poseval's 15, taken from the layout by name; the layout's others (PoseTrack's ears) are
not evaluated. :func:`bench.metrics.posetrack_eval.cleanup_data` then drops frames without a GT person, as poseval.
"""

from __future__ import annotations

import numpy as np

from bench.core.types import Episode, Skeleton
from bench.metrics.posetrack_eval import JOINTS, MIN_SCORE, PTFrame, head_size
from bench.tasks.base import scored_frames

__all__ = ["poseval_table", "poseval_supported", "poseval_frames"]


def poseval_table(skeleton: Skeleton) -> np.ndarray | None:
    """The layout's index of each of poseval's 15 joints, or None where the layout lacks one of them."""
    names = skeleton.joints
    if not all(j in names for j in JOINTS):
        return None
    return np.array([names.index(j) for j in JOINTS])


def _present(k: np.ndarray) -> np.ndarray:
    return np.isfinite(k[..., :2]).all(-1) & ~((k[..., 0] == 0) & (k[..., 1] == 0) & (k[..., 2] == 0))


def _gt(ep: Episode, table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The GT joints in poseval's order ``(T, P, 15, 3)`` and the track id of each slot ``(T, P)`` (-1: empty)."""
    j = np.asarray(ep.joints2d, dtype=np.float64)[:, :, table]
    tracks = (np.asarray(ep.track_ids) if ep.track_ids is not None
              else np.where((_present(j) & (j[..., 2] > 0)).any(-1), 0, -1))
    return j, tracks


def poseval_supported(ep: Episode) -> bool:
    """Whether ``ep`` reads as poseval reads its files: a layout with poseval's joints and a head box for every
    annotated person of a scored frame."""
    table = poseval_table(ep.skeleton)
    if table is None or ep.joints2d is None:
        return False
    rows = scored_frames(ep)
    annotated = _gt(ep, table)[1][rows] >= 0
    if not annotated.any():
        return True
    return ep.head_boxes is not None and bool(np.isfinite(np.asarray(ep.head_boxes, float)[rows][annotated]).all())


def poseval_frames(ep: Episode, pred_joints: np.ndarray | None, pred_ids: np.ndarray | None = None
                   ) -> list[PTFrame] | None:
    """``ep``'s scored frames with the prediction ``pred_joints (T, P', J, 3)`` (x, y, score in ``ep``'s layout;
    None: nothing predicted) and ``pred_ids (T, P')`` (None: the slot index is the id), or None where the layout
    lacks poseval's joints or a GT person has no head box."""
    if not poseval_supported(ep):
        return None
    table = poseval_table(ep.skeleton)
    j, tracks = _gt(ep, table)                                                  # (T, P, 15, 3), (T, P)
    t_n, p_n, k = j.shape[:3]
    heads = np.asarray(ep.head_boxes, dtype=np.float64) if ep.head_boxes is not None else None
    regions = ep.meta.get("ignore_regions") if hasattr(ep.meta, "get") else None
    pj = (np.full((t_n, 0, k, 3), np.nan) if pred_joints is None
          else np.asarray(pred_joints, dtype=np.float64)[:, :, table])
    if pj.shape[-1] == 2:
        pj = np.concatenate([pj, np.full(pj.shape[:-1] + (1,), np.nan)], axis=-1)
    pid = (np.broadcast_to(np.arange(pj.shape[1]), pj.shape[:2]) if pred_ids is None
           else np.asarray(pred_ids, dtype=np.int64))
    out = []
    for t in scored_frames(ep):
        g = np.flatnonzero(tracks[t] >= 0)
        gk, pk = j[t, g], pj[t]
        gxy = np.where(_present(gk)[..., None], gk[..., :2], np.nan)
        pp = np.flatnonzero(np.isfinite(pk[..., :2]).all(-1).any(-1) & (pid[t] >= 0))
        pxy = np.where(_present(pk[pp])[..., None], pk[pp, :, :2], np.nan)
        sc = np.where(np.isfinite(pk[pp, :, 2]), pk[pp, :, 2], MIN_SCORE)
        out.append(PTFrame(gt_xy=gxy.reshape(len(g), k, 2),
                           gt_head=head_size(heads[t, g]) if len(g) else np.zeros(0),
                           gt_ids=tracks[t, g].astype(np.int64), pr_xy=pxy.reshape(len(pp), k, 2),
                           pr_scores=sc.reshape(len(pp), k), pr_ids=pid[t, pp].astype(np.int64),
                           ignore=tuple(regions[t]) if regions is not None and t < len(regions) else ()))
    return out
