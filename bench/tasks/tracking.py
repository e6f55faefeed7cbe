"""The tracking task (paper 000, section 2.2 and Figures 7-8): per-frame poses with track ids from video.

A method returns, per video, ``Prediction.joints2d (T, P, J, 3)`` (x, y pixels, score; NaN x/y where a joint or
a slot is empty) and ``Prediction.track_ids (T, P)`` (int, -1 in empty slots), in the episode's joint layout.

Scored (see :data:`TRACKING_METRICS`, primary first):

* ``mota_joint`` — PoseTrack per-joint MOTA at PCKh 0.5 (poseval semantics: counts summed over videos per
  joint, MOTA per joint, mean over joints). Where the layout has poseval's 15 joints and every GT person a head
  box (PoseTrack) it is poseval's own number, :func:`bench.metrics.posetrack_eval.sequence_tracking_counts` on
  :mod:`bench.tasks.poseval_frames` (what ``bench score posetrack`` gives for the same files: its 15 joints,
  labelled frames, ignore regions). Elsewhere :func:`bench.metrics.tracking.pose_tracking_mota` on the layout's
  joints, with the declared substitute head size :func:`substitute_head_sizes` (COCO-17 sets such as dance
  have no head boxes).
* ``mota``, ``idf1`` — CLEAR MOTA and IDF1 on persons (TrackEval), boxes = the extent of each person's
  annotated (GT) / predicted joints, IoU similarity, threshold 0.5.
* ``hota``, ``deta``, ``assa`` — HOTA on the same keypoint-extent boxes (TrackEval's ``HOTA``,
  :mod:`bench.metrics.hota`); ``pose_hota``, ``pose_deta``, ``pose_assa`` — PoseTrack21's keypoint HOTA (per
  joint, on head-size-normalised keypoint distances, with the same head sizes; :mod:`bench.metrics.pose_hota`).
* ``track_acc_<move>`` — paper 000's per-action tracking accuracy (Figure 8: jump, spin, Thomas total spin):
  the fraction of GT joint-frames of the move's frames (``meta["frame_moves"]``) matched at PCKh 0.5 without an
  identity switch (:func:`bench.metrics.curves.action_tracking_accuracy`). All moves are in the extras.
* ``curve_fit_rate``, ``curve_fit_rate_dtw``, ``curve_dtw`` — Figure 7's pose curves: each GT track's
  root-relative 2D pose over time (2J channels) against the predicted track paired with it (the one-to-one
  assignment maximising frames with keypoint-box IoU >= 0.5, as IDF1 pairs trajectories). Fit rate = share
  of the GT track's frames deviating by <= 5 % of the curve's amplitude (:func:`pose_curve_fit_rate`), timed
  as predicted (``curve_fit_rate``) or after DTW alignment (``_dtw``, the paper's comparison algorithm);
  frames the paired track does not cover count as misfits. ``curve_dtw``: DTW distance per warping step
  divided by the amplitude (%).

Every metric has a seeded percentile-bootstrap 95 % CI over videos. Frames scored: ``Episode.labelled``
where the dataset marks labelled frames, and only frames with at least one annotated person (as poseval).
Causality is not required: the task is offline tracking.

Kept as one module: one protocol, whose per-video counts (poseval, CLEAR, identity, HOTA, pose curves) and the
pooling and bootstraps over videos that turn them into metrics are read together.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from bench.core.errors import ConfigError, MethodError
from bench.core.hashing import bytes_hash, stable_hash
from bench.metrics.bootstrap import bootstrap_ci, bootstrap_mean_ci, bootstrap_units
from bench.metrics.curves import action_tracking_accuracy, dtw_path, pose_curve_deviation
from bench.metrics.hota import combine_hota, hota
from bench.metrics.pose_hota import combine_pose_hota, pose_hota
from bench.geometry.boxes import box_iou_xywh
from bench.metrics.tracking import (PoseFrame, TrackFrame, clear_mot, combine_clear,
                                    combine_identity, head_size_xywh, identity_scores, pose_tracking_mota)
from bench.metrics.posetrack_eval import JOINTS as POSEVAL_JOINTS
from bench.metrics.posetrack_eval import sequence_tracking_counts
from bench.tasks import TASKS
from bench.tasks.base import RESAMPLE_SEED, TaskBase
from bench.tasks.poseval_frames import poseval_frames, poseval_supported
from bench.core.types import Episode, MetricSpec, MetricValue, Prediction

__all__ = ["TRACKING_METRICS", "PAPER_MOVES", "TrackingProtocol", "TrackingTask", "keypoint_boxes",
           "substitute_head_sizes"]

PAPER_MOVES = ("jump", "spin", "thomas_total_spin")   # the three moves of paper 000, Figure 8

# The metrics this task reports, primary first, as declared in bench.tasks.TASKS.
TRACKING_METRICS: tuple[MetricSpec, ...] = tuple(TASKS["tracking"].metrics)


@dataclass(frozen=True, slots=True)
class TrackingProtocol:
    pckh: float = 0.5                    # PCKh threshold of the per-joint matching
    iou: float = 0.5                     # person-level match threshold (keypoint-extent boxes)
    head_factor: float = 0.33            # substitute head size = head_factor x median torso length (see below)
    curve_tol: float = 0.05              # fit when the deviation is <= 5 % of the curve's amplitude
    skip_last_frame: bool = True         # poseval drops each video's last frame
    empty_frame_placeholder: bool = True  # poseval's placeholder miss + FP on frames with no GT or no prediction
    bootstrap_resamples: int = 1000


def _visible(joints: np.ndarray) -> np.ndarray:
    """``(..., J)`` bool: an annotated GT joint (finite x, y and visibility > 0)."""
    return np.isfinite(joints[..., :2]).all(-1) & (np.nan_to_num(joints[..., 2]) > 0)


def keypoint_boxes(xy: np.ndarray) -> np.ndarray:
    """``(N, J, 2)`` pixels with NaN for missing joints -> ``(N, 4)`` x, y, w, h of the joints' extent."""
    lo, hi = np.nanmin(xy, axis=1), np.nanmax(xy, axis=1)
    return np.concatenate([lo, hi - lo], axis=1)


def substitute_head_sizes(ep: Episode) -> np.ndarray:
    """``(T, P)`` pixels: PCKh head size for a dataset without head boxes (declared substitute).

    ``head_factor`` (0.33) x the median over the track's frames of its shoulder-midpoint to hip-midpoint
    distance: anthropometrically the head is ~0.13 and the torso ~0.30 of stature, and an MPII/PoseTrack head
    box (~head height x 0.75 head height) has 0.6 x diagonal ~0.75 head height ~0.33 torso. The median over the
    track keeps the threshold fixed through jumps, spins and bends. A track with no frame showing both shoulders
    and both hips falls back to 0.1 x the diagonal of its median keypoint box. Needs named shoulders and hips.
    """
    return _head_sizes(ep, TrackingProtocol().head_factor)


def _head_sizes(ep: Episode, factor: float) -> np.ndarray:
    j2d, ids = ep.joints2d, ep.track_ids
    names = ep.skeleton.joints
    out = np.full(ids.shape, np.nan)
    heads = ep.head_boxes
    if heads is not None:
        hb = np.asarray(heads, float)
        ok = np.isfinite(hb).all(-1)
        out[ok] = head_size_xywh(hb[ok])
    try:
        ls, rs, lh, rh = (names.index(n) for n in ("left_shoulder", "right_shoulder", "left_hip", "right_hip"))
    except ValueError:
        ls = None
    vis = _visible(j2d)
    xy = np.where(vis[..., None], j2d[..., :2], np.nan)
    for tid in np.unique(ids[ids >= 0]):
        m = (ids == tid) & ~np.isfinite(out) & vis.any(-1)
        if not m.any():
            continue
        size = np.nan
        if ls is not None:
            p = xy[ids == tid]
            torso = np.linalg.norm((p[:, ls] + p[:, rs]) / 2 - (p[:, lh] + p[:, rh]) / 2, axis=-1)
            torso = torso[np.isfinite(torso) & (torso > 0)]
            if torso.size:
                size = factor * float(np.median(torso))
        if not np.isfinite(size):
            b = keypoint_boxes(xy[m])
            size = 0.1 * float(np.median(np.hypot(b[:, 2], b[:, 3])))
        out[m] = max(size, 1.0)
    return out


@dataclass(frozen=True, slots=True)
class _Video:
    """What one video contributes: counts to pool over videos, and the tables for the extras."""

    joint_err: np.ndarray      # (J,) misses + switches + FPs (poseval's 15 joints where ``poseval``)
    joint_obj: np.ndarray      # (J,) GT joint occurrences
    joint_sw: np.ndarray       # (J,) switches
    clear: object              # ClearMOT
    ident: object              # IdentityScores
    hota: object               # HotaResult
    pose_hota: object          # PoseHotaResult (PoseTrack21's keypoint HOTA)
    actions: dict              # move -> (weighted correct, weight, frames, segments)
    fit: tuple                 # (fitting frames timed, fitting frames after DTW, GT-track frames)
    dtw: tuple                 # (sum of relative DTW over paired tracks, number of tracks)
    poseval: bool = False      # mota_joint's counts are poseval's own (bench.tasks.poseval_frames)


class TrackingTask(TaskBase):
    """Scores offline multi-person pose tracking (paper 000's tracking and synchronisation experiments)."""

    spec = TASKS["tracking"]
    metric_specs = TRACKING_METRICS
    streaming = "rerun"           # a tracker's output depends on the frames it saw: re-run on those

    def stream(self, episode: Episode, prediction: Prediction, used: np.ndarray) -> Prediction:
        """The tracks of frame ``used[i]`` (boxes, joints and ids as output then) stand for frame ``i``."""
        from bench.tasks.streaming import hold_rows

        return hold_rows(prediction, used)

    def __init__(self, protocol: TrackingProtocol | None = None):
        self.protocol = protocol or TrackingProtocol()
        p = self.protocol
        if not (0 < p.pckh and 0 < p.iou <= 1 and 0 < p.head_factor and 0 <= p.curve_tol):
            raise ConfigError(f"tracking protocol: expected pckh > 0, 0 < iou <= 1, head_factor > 0 and "
                              f"curve_tol >= 0, got {asdict(p)}")

    def protocol_hash(self) -> str:
        # v2: mota_joint is poseval's own (15 joints, ignore regions) where the layout and head boxes allow it
        return stable_hash({"task": "tracking", "v": 2, **asdict(self.protocol),
                            "metrics": [m.name for m in TRACKING_METRICS]}, default=None)

    def inputs_hash(self) -> str:
        return bytes_hash(b"tracking-inputs-v1: episodes as loaded")

    def prepare(self, episodes: Sequence[Episode], seed: int) -> list[Episode]:
        """Episodes as they are; each needs ``joints2d`` and ``track_ids`` (the targets)."""
        for ep in episodes:
            if ep.joints2d is None or ep.track_ids is None:
                raise ConfigError(f"episode {ep.id!r} of {ep.dataset!r} has no joints2d/track_ids; the tracking "
                                  f"task needs per-frame 2D poses with track ids")
        return list(episodes)

    # ------------------------------------------------------------------------------------------------ scoring
    @staticmethod
    def _frames(ep: Episode) -> np.ndarray:
        """``(T,)`` bool, frames scored: labelled (where marked) with at least one annotated person."""
        ok = ((ep.track_ids >= 0) & _visible(ep.joints2d).any(-1)).any(-1)
        lab = ep.labelled
        return ok & np.asarray(lab, bool) if lab is not None else ok

    def _check(self, ep: Episode, pred: Prediction | None) -> tuple[np.ndarray, np.ndarray]:
        if pred is None or pred.joints2d is None or pred.track_ids is None:
            raise MethodError(f"no joints2d/track_ids prediction for episode {ep.id!r}")
        j, ids = np.asarray(pred.joints2d, float), np.asarray(pred.track_ids)
        T, J = ep.joints2d.shape[0], ep.joints2d.shape[2]
        if j.ndim != 4 or j.shape[0] != T or j.shape[2] != J or j.shape[3] not in (2, 3) or ids.shape != j.shape[:2]:
            raise MethodError(f"episode {ep.id!r}: expected joints2d (T={T}, P, J={J}, 3) and track_ids (T, P), got "
                              f"{j.shape} and {ids.shape}")
        return j, ids.astype(np.int64)

    def _video(self, ep: Episode, pred: Prediction | None, strict_poseval: bool = False) -> _Video:
        p = self.protocol
        pj, pids = self._check(ep, pred)
        pxy = pj[..., :2]
        keep = self._frames(ep)
        frames = np.flatnonzero(keep)
        vis = _visible(ep.joints2d)
        gxy_all = np.where(vis[..., None], ep.joints2d[..., :2], np.nan)
        heads = _head_sizes(ep, p.head_factor)
        pose_frames, track_frames = [], []
        for t in frames:
            g = np.flatnonzero((ep.track_ids[t] >= 0) & vis[t].any(-1))
            h = np.flatnonzero((pids[t] >= 0) & np.isfinite(pxy[t]).all(-1).any(-1))
            gx, hx = gxy_all[t, g], pxy[t, h]
            pose_frames.append(PoseFrame(ep.track_ids[t, g], gx, heads[t, g], pids[t, h], hx))
            sim = box_iou_xywh(keypoint_boxes(gx), keypoint_boxes(hx)) if len(g) and len(h) else np.zeros((len(g), len(h)))
            track_frames.append(TrackFrame(ep.track_ids[t, g], pids[t, h], sim))
        res = pose_tracking_mota(pose_frames, threshold=p.pckh, skip_last_frame=p.skip_last_frame,
                                 empty_frame_placeholder=p.empty_frame_placeholder)
        err = res.num_misses + res.num_switches + res.num_false_positives
        actions = {}
        moves = ep.meta.get("frame_moves")
        if moves is not None:
            lab = np.asarray(moves, dtype=object)[frames]
            w = res.frame_objects.sum(1).astype(float)
            for move, acc in action_tracking_accuracy(lab, res.frame_correct(), weights=w).items():
                sw = acc.accuracy * acc.weight if acc.weight > 0 else 0.0
                actions[move] = (sw, acc.weight, acc.n_frames, acc.n_segments)
        fit, dtw = self._curves(ep, frames, gxy_all, pxy, pids, track_frames)
        obj, sw, strict = res.num_objects, res.num_switches, False
        if strict_poseval:
            # PoseTrack's own numbers where the layout and the annotations allow: the counts bench score posetrack
            # gives for the same files (poseval's 15 joints, its frames, ignore regions and presence rule)
            pv = poseval_frames(ep, pj, pids)
            if pv is not None:
                c = sequence_tracking_counts(pv, p.pckh)
                zero = np.zeros(len(POSEVAL_JOINTS), np.int64)
                err = zero if c is None else c["misses"] + c["switches"] + c["false_positives"]
                obj, sw = (zero, zero) if c is None else (c["objects"], c["switches"])
                strict = True
        return _Video(err, obj, sw, clear_mot(track_frames, threshold=p.iou),
                      identity_scores(track_frames, threshold=p.iou), hota(track_frames), pose_hota(pose_frames),
                      actions, fit, dtw, strict)

    def _curves(self, ep, frames, gxy, pxy, pids, track_frames) -> tuple[tuple, tuple]:
        """Pose-curve fit (timed and DTW-aligned) and relative DTW of each GT track vs its paired predicted one."""
        p = self.protocol
        root = list(ep.skeleton.root) or [0]
        gt_tracks = np.unique(ep.track_ids[frames][ep.track_ids[frames] >= 0])
        pr_tracks = np.unique(pids[frames][pids[frames] >= 0])
        overlap = np.zeros((len(gt_tracks), len(pr_tracks)))
        for f in track_frames:
            r, c = np.nonzero(f.sim >= p.iou)
            np.add.at(overlap, (np.searchsorted(gt_tracks, f.gt_ids[r]), np.searchsorted(pr_tracks, f.tr_ids[c])), 1)
        pair = {}
        if overlap.size:
            for r, c in zip(*linear_sum_assignment(-overlap)):
                if overlap[r, c] > 0:
                    pair[int(gt_tracks[r])] = int(pr_tracks[c])
        fit_t = fit_d = n_frames = 0
        dtw_sum, dtw_n = 0.0, 0
        for gid in gt_tracks.tolist():
            ts, slots = np.nonzero(ep.track_ids[frames] == gid)
            g = gxy[frames[ts], slots]                                         # (N, J, 2)
            ok = np.isfinite(g).all((1, 2))
            if ok.sum() < 2:
                continue                                   # a curve needs every joint in at least two frames
            t_ok = frames[ts[ok]]
            ref = (g[ok] - g[ok][:, root].mean(1, keepdims=True)).reshape(ok.sum(), -1)
            amp = float(np.linalg.norm(np.ptp(ref, axis=0)))
            if amp == 0:
                continue
            n_frames += len(ref)
            hid = pair.get(gid)
            if hid is None:
                continue
            cur = np.full((len(t_ok),) + pxy.shape[2:], np.nan)
            for k, t in enumerate(t_ok):
                s = np.flatnonzero(pids[t] == hid)
                if len(s):
                    cur[k] = pxy[t, s[0]]
            cur = (cur - cur[:, root].mean(1, keepdims=True)).reshape(len(t_ok), -1)
            have = np.isfinite(cur).all(1)
            if have.sum() == 0:
                continue
            dev = np.full(len(ref), np.inf)
            dev[have] = pose_curve_deviation(cur[have], ref[have], scale=amp)
            fit_t += int((dev <= p.curve_tol).sum())
            dist, path = dtw_path(ref, cur[have])
            dev_d = np.linalg.norm(ref[path[:, 0]] - cur[have][path[:, 1]], axis=1)
            per_ref = np.bincount(path[:, 0], dev_d, len(ref)) / np.bincount(path[:, 0], minlength=len(ref)) / amp
            fit_d += int((per_ref <= p.curve_tol).sum())
            dtw_sum += dist / len(path) / amp
            dtw_n += 1
        return (fit_t, fit_d, n_frames), (dtw_sum, dtw_n)

    def _videos(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> list[_Video]:
        by_id = {p.episode_id: p for p in predictions}
        if not episodes:
            raise MethodError("no tracking episodes to score")
        p = self.protocol
        # mota_joint is poseval's own where every video allows it (layout with poseval's joints, head boxes) and
        # the protocol is poseval's; otherwise the layout's joints with pose_tracking_mota, for every video alike
        strict = (p.skip_last_frame and p.empty_frame_placeholder
                  and all(poseval_supported(ep) for ep in episodes))
        return [self._video(ep, by_id.get(ep.id), strict) for ep in episodes]

    def score(self, episodes: Sequence[Episode], predictions: Sequence[Prediction], seed: int) -> list[MetricValue]:
        return self._score(episodes, predictions, seed, resample=True)

    def values(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> dict[str, float]:
        """The metric values of :meth:`score` without its bootstraps (what a deadline curve plots at each latency;
        the bootstraps are most of a score's time)."""
        return {m.name: m.value for m in self._score(episodes, predictions, RESAMPLE_SEED, resample=False)}

    def _score(self, episodes: Sequence[Episode], predictions: Sequence[Prediction], seed: int, *,
               resample: bool) -> list[MetricValue]:
        vids = self._videos(episodes, predictions)
        n = len(vids)
        R = self.protocol.bootstrap_resamples
        specs = {m.name: m for m in TRACKING_METRICS}
        out: list[MetricValue] = []
        nan = float("nan")

        def add(name: str, value: float, ci: tuple, units: int, protocol: str) -> None:
            s = specs[name]
            out.append(MetricValue(s.name, float(value), s.direction, s.unit, n=units, ci_low=ci[0], ci_high=ci[1],
                                   unit_of_analysis="video", protocol=protocol,
                                   per_unit=ci[2] if len(ci) > 2 else None))

        def no_ci(*_a: object, **_k: object) -> tuple[float, float]:
            return nan, nan

        # without resampling: the same values, every CI left NaN
        units_ci, ci, mean_ci = (bootstrap_units, bootstrap_ci, bootstrap_mean_ci) if resample else (no_ci,) * 3

        ids = [ep.id for ep in episodes]      # the ranked metrics (MOTA) keep their per-video scores

        err = np.stack([v.joint_err for v in vids]).astype(float)              # (V, J)
        obj = np.stack([v.joint_obj for v in vids]).astype(float)

        def mota_joint(idx: np.ndarray) -> float:
            o = obj[idx].sum(0)
            with np.errstate(invalid="ignore", divide="ignore"):
                m = 100 * (1 - err[idx].sum(0) / np.where(o > 0, o, np.nan))
            m = m[np.isfinite(m)]
            return float(m.mean()) if m.size else 0.0

        heads = "head boxes" if any(ep.head_boxes is not None for ep in episodes) else \
            f"substitute head size {self.protocol.head_factor} x median torso length (no head boxes)"
        joints = ("poseval's 15 joints, its frames, ignore regions and presence rule: bench score posetrack's "
                  "MOTA Total for the same files" if vids[0].poseval else "the layout's joints")
        if obj.sum() > 0:  # poseval skips each video's last frame: one-frame videos leave nothing to score
            add("mota_joint", mota_joint(np.arange(n)), units_ci(ids, mota_joint, seed=seed, resamples=R), n,
                f"poseval: per joint 100(1-(miss+IDSW+FP)/GT) over all videos, mean over joints; {joints}; PCKh "
                f"{self.protocol.pckh} with {heads}; last frame skipped={self.protocol.skip_last_frame}")
        cl = [v.clear for v in vids]
        idents = [v.ident for v in vids]
        add("mota", 100 * combine_clear(cl).mota,
            units_ci(ids, lambda i: 100 * combine_clear([cl[k] for k in i]).mota, seed=seed, resamples=R), n,
            f"TrackEval CLEAR, keypoint-extent boxes, IoU >= {self.protocol.iou}, counts summed over videos")
        add("idf1", 100 * combine_identity(idents).idf1,
            ci(n, lambda i: 100 * combine_identity([idents[k] for k in i]).idf1, seed=seed, resamples=R), n,
            f"TrackEval identity, keypoint-extent boxes, IoU >= {self.protocol.iou}, counts summed over videos")
        hs = [v.hota for v in vids]
        for name, key in (("hota", "HOTA"), ("deta", "DetA"), ("assa", "AssA")):
            add(name, 100 * combine_hota(hs).summary()[key],
                ci(n, lambda i, key=key: 100 * combine_hota([hs[k] for k in i]).summary()[key], seed=seed,
                             resamples=R), n,
                f"TrackEval HOTA ({key}), keypoint-extent boxes, mean over alpha 0.05..0.95, videos combined as "
                "TrackEval combines sequences")
        ph = [v.pose_hota for v in vids]
        for name, key in (("pose_hota", "HOTA"), ("pose_deta", "DetA"), ("pose_assa", "AssA")):
            add(name, 100 * combine_pose_hota(ph).summary()[key],
                ci(n, lambda i, key=key: 100 * combine_pose_hota([ph[k] for k in i]).summary()[key],
                             seed=seed, resamples=R), n,
                f"PoseTrack21 keypoint HOTA ({key}): per joint, similarity max(0, 1 - d / 0.5001 head sizes), "
                f"Hungarian per frame and joint on that similarity; the total column, videos combined as the "
                f"PoseTrack21 kit combines sequences")
        for move in PAPER_MOVES:
            sums = np.array([v.actions.get(move, (0.0, 0.0))[0] for v in vids])
            wts = np.array([v.actions.get(move, (0.0, 0.0))[1] for v in vids])
            has = wts > 0
            if not has.any():
                continue        # no frame of this move among the scored videos (e.g. PoseTrack)
            lo, hi = mean_ci(sums[has], wts[has], seed=seed, resamples=R)
            add(f"track_acc_{move}", 100 * sums.sum() / wts.sum(), (100 * lo, 100 * hi), int(has.sum()),
                f"GT joint-frames of {move} frames matched at PCKh {self.protocol.pckh} without an id switch, "
                f"pooled over {int(has.sum())} videos")
        fit = np.array([v.fit for v in vids], float)                           # (V, 3)
        if fit[:, 2].sum() > 0:
            use = fit[:, 2] > 0
            for name, col, how in (("curve_fit_rate", 0, "timed as predicted"), ("curve_fit_rate_dtw", 1,
                                                                                  "after DTW alignment")):
                lo, hi = mean_ci(fit[use, col], fit[use, 2], seed=seed, resamples=R)
                add(name, 100 * fit[:, col].sum() / fit[:, 2].sum(), (100 * lo, 100 * hi), int(use.sum()),
                    f"root-relative 2D pose curve of each GT track vs its paired predicted track, {how}; a frame "
                    f"fits when its deviation <= {self.protocol.curve_tol:g} x amplitude; uncovered frames misfit")
        dtw = np.array([v.dtw for v in vids], float)
        if dtw[:, 1].sum() > 0:
            use = dtw[:, 1] > 0
            lo, hi = mean_ci(dtw[use, 0], dtw[use, 1], seed=seed, resamples=R)
            add("curve_dtw", 100 * dtw[:, 0].sum() / dtw[:, 1].sum(), (100 * lo, 100 * hi), int(use.sum()),
                "classic DTW (Euclidean per frame) of GT-track vs paired-track pose curves, per warping step, "
                "divided by the GT curve's amplitude; mean over paired tracks")
        return out

    def extras(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> dict[str, object]:
        """Per-joint MOTA, CLEAR/identity counts, every move's tracking accuracy and per-video MOTA."""
        vids = self._videos(episodes, predictions)
        err = np.sum([v.joint_err for v in vids], axis=0).astype(float)
        obj = np.sum([v.joint_obj for v in vids], axis=0).astype(float)
        with np.errstate(invalid="ignore", divide="ignore"):
            per_joint = 100 * (1 - err / np.where(obj > 0, obj, np.nan))
        names = (list(POSEVAL_JOINTS) if vids[0].poseval else list(episodes[0].skeleton.joints)
                 if len(per_joint) == episodes[0].skeleton.num_joints else [str(j) for j in range(len(per_joint))])
        cl, ident = combine_clear([v.clear for v in vids]), combine_identity([v.ident for v in vids])
        moves: dict[str, list[float]] = {}
        for v in vids:
            for m, (s, w, nf, ns) in v.actions.items():
                acc = moves.setdefault(m, [0.0, 0.0, 0, 0])
                acc[0] += s
                acc[1] += w
                acc[2] += nf
                acc[3] += ns
        return {
            "mota_per_joint": {k: (None if not np.isfinite(x) else float(x)) for k, x in zip(names, per_joint)},
            "joint_switches": int(np.sum([v.joint_sw for v in vids])),
            "clear": {k: getattr(cl, k) for k in ("mota", "motp", "tp", "fn", "fp", "idsw", "frag", "mt", "pt", "ml")},
            "identity": {k: getattr(ident, k) for k in ("idf1", "idp", "idr", "idtp", "idfn", "idfp")},
            "action_tracking_accuracy": {m: {"accuracy_pct": 100 * a[0] / a[1] if a[1] > 0 else None,
                                             "frames": int(a[2]), "segments": int(a[3])} for m, a in moves.items()},
            "per_video_mota": {ep.id: float(v.clear.mota * 100) for ep, v in zip(episodes, vids)},
        }
