"""pose-tracker: the simple tracking baseline of the tracking task — per-frame poses linked by OKS + Hungarian.

Per frame a pose source gives the persons' 2D joints; each is linked to the live track whose last pose it is
most similar to by OKS (COCO's object keypoint similarity, the track's keypoint-extent area as scale), one-to-one
by the Hungarian algorithm, pairs below ``min_oks`` forbidden; unmatched poses start new tracks and a track
unseen for ``max_age`` frames ends. This is the "simple baseline" tracker of Xiao et al. (ECCV 2018) with OKS
as the similarity and an optimal instead of greedy assignment (as the tracking task's brief asks).

Pose sources (``Config.pose_source``):

* ``"oracle-noisy"`` (the default: it needs no model, so the tracker can be measured on its own): the episode's
  ground-truth joints plus seeded Gaussian noise (``noise`` x the person's keypoint-box diagonal, per
  coordinate), joints dropped with
  ``joint_drop``, persons missed with ``person_miss``, and the persons of each frame shuffled so that no
  identity leaks through slot order. It is an oracle: leaderboard rows must say so (the config names it).
* any registered method supporting task ``keypoints2d`` (e.g. ``"blazepose"``): run on the episode (frames plus
  ground-truth person boxes, the keypoints2d inputs); its per-frame persons are linked here. A learned source
  (``"mc-hrnet-am"``) is fitted on the cell's training episodes first. The presets ``--preset blazepose`` and
  ``--preset mc_hrnet_am`` name the two sources paper 000's tracker brief asks for.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from bench.methods.base import Method
from bench.core.errors import ConfigError, MethodError
from bench.core.types import Episode, Prediction

__all__ = ["PoseTracker", "PoseTrackerConfig", "oks_matrix", "link_poses", "oracle_noisy_poses"]

ORACLE = "oracle-noisy"


@dataclass(frozen=True, slots=True)
class PoseTrackerConfig:
    pose_source: str = ORACLE      # "oracle-noisy" or a registered keypoints2d method name
    noise: float = 0.02            # oracle: joint noise std as a fraction of the person's keypoint-box diagonal
    joint_drop: float = 0.05       # oracle: probability that a joint is not detected
    person_miss: float = 0.02      # oracle: probability that a person is missed in a frame
    min_oks: float = 0.2           # link only pairs with OKS >= this
    max_age: int = 10              # frames a track survives without a match
    min_score: float = 0.0         # a source joint with score below this counts as missing

    @classmethod
    def blazepose(cls) -> "PoseTrackerConfig":
        """Per-frame poses from MediaPipe BlazePose (the real pretrained model) in the GT person boxes."""
        return cls(pose_source="blazepose")

    @classmethod
    def mc_hrnet_am(cls) -> "PoseTrackerConfig":
        """Per-frame poses from MC-HRNet-AM (small config), trained on the cell's training videos."""
        return cls(pose_source="mc-hrnet-am")

    @classmethod
    def zoo(cls) -> "PoseTrackerConfig":
        """Per-frame poses from MC-HRNet-AM's zoo checkpoint for the cell's dataset and seed (no training)."""
        return cls(pose_source="mc-hrnet-am")

    def __post_init__(self) -> None:
        if not isinstance(self.pose_source, str) or not self.pose_source:
            raise ConfigError(f"PoseTrackerConfig.pose_source must name a pose source, got {self.pose_source!r}")
        for name in ("noise", "joint_drop", "person_miss", "min_oks"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 <= v and (name == "noise" or v < 1)):
                raise ConfigError(f"PoseTrackerConfig.{name} must be >= 0 (and < 1 for a probability), got {v!r}")
        if not (isinstance(self.max_age, int) and self.max_age >= 1):
            raise ConfigError(f"PoseTrackerConfig.max_age must be an int >= 1, got {self.max_age!r}")


def oks_matrix(a: np.ndarray, b: np.ndarray, sigmas: np.ndarray | None) -> np.ndarray:
    """COCO OKS of every pair: ``a (N, J, 2)`` reference poses (scale from their extent), ``b (M, J, 2)``.

    Joints missing (NaN) in either pose are left out; a pair with no common joint scores 0. Without
    layout sigmas every joint uses 0.08 (a mid-range COCO value).
    """
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    k = 2 * (np.full(a.shape[1], 0.08) if sigmas is None else np.asarray(sigmas, float))
    ext = np.nanmax(a, axis=1) - np.nanmin(a, axis=1)                      # (N, 2)
    area = np.maximum(np.prod(ext, axis=1), 1.0)
    d2 = ((a[:, None] - b[None]) ** 2).sum(-1)                             # (N, M, J)
    e = np.exp(-d2 / (2 * area[:, None, None] * k[None, None] ** 2))
    valid = np.isfinite(d2)
    n = valid.sum(-1)
    return np.where(n > 0, np.where(valid, e, 0).sum(-1) / np.maximum(n, 1), 0.0)


def link_poses(poses: Sequence[np.ndarray], sigmas: np.ndarray | None, *, min_oks: float = 0.2,
               max_age: int = 10) -> list[np.ndarray]:
    """Track ids for per-frame poses: ``poses[t] (N_t, J, 2)`` -> ``ids[t] (N_t,)`` int >= 0, deterministic."""
    tracks: dict[int, tuple[np.ndarray, int]] = {}   # id -> (last pose, frame last seen)
    next_id, out = 0, []
    for t, cur in enumerate(poses):
        live = [i for i, (_, seen) in tracks.items() if t - seen <= max_age]
        ids = np.full(len(cur), -1, dtype=np.int64)
        if live and len(cur):
            sim = oks_matrix(np.stack([tracks[i][0] for i in live]), cur, sigmas)   # (L, N_t)
            rows, cols = linear_sum_assignment(-sim)
            for r, c in zip(rows, cols):
                if sim[r, c] >= min_oks:
                    ids[c] = live[r]
        for c in range(len(cur)):
            if ids[c] < 0:
                ids[c], next_id = next_id, next_id + 1
            tracks[int(ids[c])] = (cur[c], t)
        out.append(ids)
    return out


def oracle_noisy_poses(ep: Episode, cfg: PoseTrackerConfig, seed: int) -> list[np.ndarray]:
    """The oracle source: per frame ``(N_t, J, 3)`` GT joints + noise, drops and misses, persons shuffled."""
    rng = np.random.default_rng([seed, *ep.id.encode()])
    out = []
    for t in range(ep.joints2d.shape[0]):
        j = ep.joints2d[t]
        vis = np.isfinite(j[..., :2]).all(-1) & (np.nan_to_num(j[..., 2]) > 0)
        keep = np.flatnonzero((ep.track_ids[t] >= 0) & vis.any(-1) & (rng.random(len(j)) >= cfg.person_miss))
        keep = rng.permutation(keep)
        frame = np.full((len(keep), j.shape[1], 3), np.nan)
        for k, s in enumerate(keep):
            xy = np.where(vis[s][:, None], j[s, :, :2], np.nan)
            diag = float(np.hypot(*(np.nanmax(xy, 0) - np.nanmin(xy, 0))))
            xy = xy + rng.normal(0, cfg.noise * diag, xy.shape)
            xy[rng.random(len(xy)) < cfg.joint_drop] = np.nan
            frame[k, :, :2] = xy
            frame[k, :, 2] = np.where(np.isfinite(xy).all(-1), 1.0, 0.0)
        out.append(frame)
    return out


def stack_tracks(per_frame: Sequence[np.ndarray], ids: Sequence[np.ndarray], num_joints: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame persons and ids -> ``joints2d (T, P, J, 3)`` (NaN padding) and ``track_ids (T, P)`` (-1)."""
    P = max([len(x) for x in per_frame] + [1])
    j = np.full((len(per_frame), P, num_joints, 3), np.nan)
    tid = np.full((len(per_frame), P), -1, dtype=np.int64)
    for t, (x, i) in enumerate(zip(per_frame, ids)):
        j[t, :len(x)] = x
        tid[t, :len(x)] = i
    return j, tid


class PoseTracker(Method):
    """Per-frame poses from a pose source, linked across frames by OKS and the Hungarian algorithm."""

    name = "pose-tracker"
    version = "1"
    seeded = True            # the oracle preset's pose noise, and the trained source model, follow the seed
    tasks = ("tracking",)
    Config = PoseTrackerConfig

    @classmethod
    def reads_ground_truth(cls, config) -> bool:
        return config.get("pose_source", ORACLE) == ORACLE      # the default noisy poses are the ground truth's

    def __init__(self, config: PoseTrackerConfig | None = None, *, seed: int = 0):
        super().__init__(config, seed=seed)
        self._source: Any = None

    def _pose_method(self):
        if self.config.pose_source == ORACLE:
            return None
        if self._source is None:
            from bench.methods.registry import methods

            cls = methods.get(self.config.pose_source)       # "did you mean" error on unknown names
            if "keypoints2d" not in getattr(cls, "tasks", ()):
                raise ConfigError(f"pose source {self.config.pose_source!r} does not support task 'keypoints2d' "
                                  f"(its tasks: {', '.join(cls.tasks)})")
            self._source = cls(seed=self.seed)
        return self._source

    @classmethod
    def zoo_method(cls, config: PoseTrackerConfig) -> str:
        if config.pose_source == ORACLE:
            raise ConfigError(f"{cls.name}: the oracle pose source has no zoo checkpoint; --preset zoo tracks the "
                              f"poses of a learned source's checkpoint")
        return config.pose_source

    def load_zoo(self, path) -> None:
        self._pose_method().load(path)

    def learns(self) -> bool:
        src = self._pose_method()
        return src is not None and src.learns()

    def fit(self, train: Sequence[Episode], task: str) -> None:
        if task not in self.tasks:
            raise ConfigError(f"{self.name} supports task 'tracking', got {task!r}")
        src = self._pose_method()
        if src is not None and train:
            src.fit(train, "keypoints2d")

    def detections(self, ep: Episode) -> list[np.ndarray]:
        """Per frame ``(N_t, J, 3)``: x, y, score of every person the pose source reports."""
        if ep.joints2d is None and self.config.pose_source == ORACLE:
            raise MethodError(f"{self.name}: the oracle-noisy source needs the episode's joints2d ({ep.id!r})")
        src = self._pose_method()
        if src is None:
            return oracle_noisy_poses(ep, self.config, self.seed)
        # a keypoints2d method reads frames + GT boxes; hide the GT joints and ids from it
        (pred,) = src.predict([replace(ep, joints2d=None, track_ids=None)])
        j = np.asarray(pred.joints2d, float)
        out = []
        for t in range(j.shape[0]):
            x = j[t].copy()
            x[x[..., 2] < self.config.min_score, :2] = np.nan
            out.append(x[np.isfinite(x[..., :2]).all(-1).any(-1)])
        return out

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        preds = []
        for ep in episodes:
            dets = self.detections(ep)
            sig = None if ep.skeleton.sigmas is None else np.asarray(ep.skeleton.sigmas)
            ids = link_poses([d[..., :2] for d in dets], sig, min_oks=self.config.min_oks,
                             max_age=self.config.max_age)
            j, tid = stack_tracks(dets, ids, ep.skeleton.num_joints)
            preds.append(Prediction(ep.id, joints2d=j, track_ids=tid))
        return preds

    def latency_step(self, episode: Episode):
        """One frame: the pose source on the middle frame (a learned or pretrained source's own step; the oracle
        costs nothing), then linking its persons to tracks holding the previous frame's poses."""
        dets = self.detections(episode)
        t = len(dets) // 2
        sig = None if episode.skeleton.sigmas is None else np.asarray(episode.skeleton.sigmas)
        prev, cur = dets[max(t - 1, 0)][..., :2], dets[t][..., :2]

        def link():
            return link_poses([prev, cur], sig, min_oks=self.config.min_oks, max_age=self.config.max_age)

        src = self._pose_method()
        pose = None if src is None else src.latency_step(replace(episode, joints2d=None, track_ids=None))
        if pose is None:
            return link

        def step():
            pose()
            return link()

        return step
