"""mean-pose: the floor of top-down 2D keypoints on ground-truth boxes. numpy only.

The keypoints2d protocol hands every method the annotated person boxes, and a box alone says much about where a
person's joints are. ``mean-pose`` learns nothing else: each joint's mean position relative to its box,
``((x - box_x) / box_w, (y - box_y) / box_h)``, averaged over the labelled joints of every training person, is
placed in each test box. A learned keypoint model that does not beat it has learned nothing beyond the box.

Joint scores are each joint's labelled fraction in training; the person score is 1, so COCO's ranking of
persons is a tie. A model of the COCO-17 layout fills other layouts through their map to COCO-17
(:func:`bench.geometry.skeletons.trained_to_layout`), as the learned keypoint models do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bench.methods.base import Method
from bench.core.errors import ConfigError, MethodError
from bench.geometry.skeletons import trained_to_layout
from bench.core.types import Episode, Prediction

__all__ = ["MeanPose", "MeanPoseConfig"]


@dataclass(frozen=True, slots=True)
class MeanPoseConfig:
    """mean-pose has no parameters."""


def _valid(boxes: np.ndarray) -> np.ndarray:
    return np.isfinite(boxes).all(axis=-1) & (boxes[..., 2] > 1) & (boxes[..., 3] > 1)


class MeanPose(Method):
    """Each joint at its training mean position relative to the person box."""

    name = "mean-pose"
    version = "1"
    tasks = ("keypoints2d",)
    Config = MeanPoseConfig

    def __init__(self, config: MeanPoseConfig | None = None, *, seed: int = 0):
        super().__init__(config, seed=seed)
        self.layout: str | None = None
        self.rel = np.zeros((0, 2))          # (J, 2) mean joint position in box units
        self.score = np.zeros(0)             # (J,) fraction of training persons with the joint labelled
        self.persons = 0

    def fit(self, train: Sequence[Episode], task: str) -> None:
        if task not in self.tasks:
            raise ConfigError(f"{self.name} supports task 'keypoints2d', got {task!r}")
        layouts = {ep.skeleton.name for ep in train}
        if len(layouts) != 1:
            raise MethodError(f"{self.name}: fit needs training episodes of one joint layout, got "
                              f"{sorted(layouts) or 'none'}")
        sums, counts, persons = 0.0, 0, 0          # (J, 2) and (J,) once an episode is added
        for ep in train:
            if ep.joints2d is None or ep.boxes is None:
                raise MethodError(f"{self.name}: training episode {ep.id!r} has no joints2d or boxes")
            j, b = np.asarray(ep.joints2d, float), np.asarray(ep.boxes, float)   # (T, P, J, 3), (T, P, 4)
            box_ok = _valid(b)[..., None]                                        # (T, P, 1)
            ok = box_ok & (j[..., 2] > 0) & np.isfinite(j[..., :2]).all(axis=-1)   # (T, P, J)
            rel = (j[..., :2] - b[..., None, :2]) / np.where(box_ok, b[..., 2:], 1.0)[..., None, :]
            sums = sums + np.where(ok[..., None], rel, 0.0).reshape(-1, *rel.shape[-2:]).sum(axis=0)
            counts = counts + ok.reshape(-1, ok.shape[-1]).sum(axis=0)
            persons += int(ok.any(axis=-1).sum())
        if not persons:
            raise MethodError(f"{self.name}: no training person has a box and a labelled joint")
        self.layout = layouts.pop()
        self.rel = np.where(counts[:, None] > 0, sums / np.maximum(counts, 1)[:, None], np.nan)
        self.score = counts / persons
        self.persons = persons

    def _place(self, boxes: np.ndarray, skeleton, where: str) -> tuple[np.ndarray, np.ndarray]:
        """``joints2d (T, P, J', 3)`` in ``skeleton``'s layout and person scores ``(T, P)`` for ``boxes``."""
        b = np.asarray(boxes, float)                                          # (T, P, 4)
        ok = _valid(b)
        xy = b[..., None, :2] + self.rel[None, None] * b[..., None, 2:]        # (T, P, J, 2)
        j2d = np.concatenate([xy, np.broadcast_to(self.score, xy.shape[:-1])[..., None]], axis=-1)
        j2d[~ok] = np.nan
        j2d[~np.isfinite(j2d[..., 0]), 2] = 0.0                               # no box, or never labelled
        j2d = trained_to_layout(j2d, self.layout, skeleton, method=self.name, where=where, kind="mean pose")
        return j2d, ok.astype(float)

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        if self.layout is None:
            raise MethodError(f"{self.name}: call fit (or --pretrain-on a set with boxes) before predict")
        out = []
        for ep in episodes:
            if ep.boxes is None:
                raise MethodError(f"episode {ep.id!r}: keypoints2d needs ground-truth boxes")
            j2d, scores = self._place(ep.boxes, ep.skeleton, f"episode {ep.id!r}")
            out.append(Prediction(episode_id=ep.id, joints2d=j2d, scores=scores))
        return out

    def latency_step(self, episode: Episode):
        """Placing the mean pose in one frame's boxes."""
        if self.layout is None or episode.boxes is None:
            return None
        boxes = np.asarray(episode.boxes)[:1]
        return lambda: self._place(boxes, episode.skeleton, f"episode {episode.id!r}")
