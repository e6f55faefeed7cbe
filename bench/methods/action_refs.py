"""Classical references for the action task: ``majority`` and ``knn-dtw``. numpy only.

- ``majority``: the training fold's most frequent class for every test episode (ties: the first class in
  sorted order). The floor every learned action method must clear.
- ``knn-dtw``: k-nearest neighbours under dynamic time warping on paper 003's pre-processed skeleton sequences
  (torso-relative, height-normalised, resampled; :mod:`bench.methods.skeleton_cnn.preprocess`), all joints,
  with mirrored copies of the training sequences in the gallery as paper 003 adds them to its training set.
  DTW is the classic one of :func:`bench.metrics.curves.dtw_distance` (Euclidean local cost over the flattened
  ``J x 3`` frame, steps (1,0), (0,1), (1,1)), computed for one query against the whole gallery at once.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bench.methods.base import Method
from bench.methods.skeleton_cnn.preprocess import prepare_sequence
from bench.core.errors import ConfigError, MethodError
from bench.core.types import Episode, Prediction

__all__ = ["Majority", "MajorityConfig", "KnnDTW", "KnnDTWConfig", "batch_dtw"]

LABEL = "action"


def _labels(train: Sequence[Episode], method: str) -> list[str]:
    if not train:
        raise MethodError(f"{method}: fit needs at least one training episode")
    missing = [ep.id for ep in train if LABEL not in ep.labels]
    if missing:
        raise MethodError(f"{method}: training episodes without an {LABEL!r} label: {missing[:3]}")
    return [ep.labels[LABEL] for ep in train]


@dataclass(frozen=True, slots=True)
class MajorityConfig:
    """majority has no parameters."""


class Majority(Method):
    """Predicts the training fold's most frequent class; ``class_scores`` are the training class frequencies."""

    name = "majority"
    version = "1"
    tasks = ("action",)
    Config = MajorityConfig

    def __init__(self, config: MajorityConfig | None = None, *, seed: int = 0):
        super().__init__(config, seed=seed)
        self.classes: list[str] = []
        self.freq = np.zeros(0)

    def fit(self, train: Sequence[Episode], task: str) -> None:
        if task not in self.tasks:
            raise ConfigError(f"{self.name} supports task 'action', got {task!r}")
        counts = Counter(_labels(train, self.name))
        self.classes = sorted(counts)
        self.freq = np.array([counts[c] for c in self.classes], dtype=float) / len(train)

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        if not self.classes:
            raise MethodError(f"{self.name}: predict called before fit")
        label = self.classes[int(np.argmax(self.freq))]            # argmax keeps the first of ties
        return [Prediction(episode_id=ep.id, label=label, class_scores=self.freq.copy()) for ep in episodes]

    def latency_step(self, episode: Episode):
        label = self.classes[int(np.argmax(self.freq))] if self.classes else None
        return lambda: label


def batch_dtw(query: np.ndarray, gallery: np.ndarray) -> np.ndarray:
    """DTW distances ``(G,)`` of ``query (N, D)`` to each of ``gallery (G, M, D)``; equals ``dtw_distance``.

    The anti-diagonal sweep of :func:`bench.metrics.curves.dtw_distance`, vectorised over the gallery.
    """
    q = np.asarray(query, dtype=float)
    g = np.asarray(gallery, dtype=float)
    if q.ndim != 2 or g.ndim != 3 or q.shape[1] != g.shape[2]:
        raise MethodError(f"expected query (N, D) and gallery (G, M, D), got {q.shape} and {g.shape}")
    n, m = q.shape[0], g.shape[1]
    cost = np.linalg.norm(q[None, :, None, :] - g[:, None, :, :], axis=-1)   # (G, N, M)
    acc = np.full((g.shape[0], n + 1, m + 1), np.inf)
    acc[:, 0, 0] = 0.0
    for k in range(2, n + m + 1):
        i = np.arange(max(1, k - m), min(n, k - 1) + 1)
        j = k - i
        best = np.minimum(np.minimum(acc[:, i - 1, j - 1], acc[:, i - 1, j]), acc[:, i, j - 1])
        acc[:, i, j] = cost[:, i - 1, j - 1] + best
    return acc[:, n, m]


@dataclass(frozen=True, slots=True)
class KnnDTWConfig:
    """k-NN under DTW on pre-processed sequences."""

    k: int = 1                 # neighbours that vote; ties go to the class of the nearest among them
    frames: int = 30           # sequences resampled to this many frames (paper 003's N_frames)
    mirror: bool = True        # add mirrored training sequences to the gallery (paper 003, 2.2.2)

    def __post_init__(self) -> None:
        for name, low in (("k", 1), ("frames", 2)):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= low):
                raise ConfigError(f"KnnDTWConfig.{name} must be an int >= {low}, got {v!r}")
        if not isinstance(self.mirror, bool):
            raise ConfigError(f"KnnDTWConfig.mirror must be true or false, got {self.mirror!r}")


class KnnDTW(Method):
    """k-nearest neighbours with DTW distance on torso-relative, height-normalised joint sequences.

    ``class_scores (C,)``: minus the smallest DTW distance to a gallery sequence of each class (higher is
    closer), in ``self.classes`` order.
    """

    name = "knn-dtw"
    version = "1"
    tasks = ("action",)
    Config = KnnDTWConfig

    def __init__(self, config: KnnDTWConfig | None = None, *, seed: int = 0):
        super().__init__(config, seed=seed)
        self.classes: list[str] = []
        self.skeleton_name = ""
        self._gallery = np.zeros((0, 0, 0))     # (G, frames, J*3)
        self._targets = np.zeros(0, dtype=int)  # (G,) class index

    def _sequence(self, ep: Episode, mirrored: bool = False) -> np.ndarray:
        pos = prepare_sequence(ep, self.config.frames, mirrored=mirrored).positions   # (frames, J, 3)
        return pos.reshape(pos.shape[0], -1)

    def fit(self, train: Sequence[Episode], task: str) -> None:
        if task not in self.tasks:
            raise ConfigError(f"{self.name} supports task 'action', got {task!r}")
        labels = _labels(train, self.name)
        layouts = sorted({ep.skeleton.name for ep in train})
        if len(layouts) != 1:
            raise MethodError(f"{self.name}: training episodes mix skeleton layouts {layouts}; expected one")
        self.skeleton_name = layouts[0]
        self.classes = sorted(set(labels))
        index = {c: i for i, c in enumerate(self.classes)}
        variants = (False, True) if self.config.mirror else (False,)
        self._gallery = np.stack([self._sequence(ep, m) for ep in train for m in variants])
        self._targets = np.array([index[lab] for lab in labels for _ in variants])

    def _classify(self, ep: Episode) -> Prediction:
        if ep.skeleton.name != self.skeleton_name:
            raise MethodError(f"{self.name}: episode {ep.id!r} uses layout {ep.skeleton.name!r}, the gallery "
                              f"holds {self.skeleton_name!r}")
        dist = batch_dtw(self._sequence(ep), self._gallery)                  # (G,)
        near = np.argsort(dist, kind="stable")[: self.config.k]
        votes = np.bincount(self._targets[near], minlength=len(self.classes))
        tied = np.flatnonzero(votes == votes.max())
        label = next(int(t) for t in self._targets[near] if t in tied)      # nearest of the tied classes
        nearest = np.full(len(self.classes), np.inf)
        np.minimum.at(nearest, self._targets, dist)                          # (C,) closest per class
        return Prediction(episode_id=ep.id, label=self.classes[label], class_scores=-nearest)

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        if not self.classes:
            raise MethodError(f"{self.name}: predict called before fit")
        return [self._classify(ep) for ep in episodes]

    def latency_step(self, episode: Episode):
        """One decision on the last ``frames`` frames (paper 003's one-second window) against the gallery."""
        if not self.classes:
            return None
        from dataclasses import replace

        recent = replace(episode, joints3d=episode.joints3d[-self.config.frames:])
        return lambda: self._classify(recent)
