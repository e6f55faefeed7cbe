"""Classical references for the action task: ``majority`` and ``knn-dtw``. numpy only.

- ``majority``: the training fold's most frequent class for every test episode (ties: the first class in
  sorted order). The floor every learned action method must clear.
- ``knn-dtw``: k-nearest neighbours under dynamic time warping on paper 003's pre-processed skeleton sequences
  (torso-relative, height-normalised, resampled; :mod:`bench.methods.skeleton_cnn.preprocess`), all joints,
  with mirrored copies of the training sequences in the gallery as paper 003 adds them to its training set.
  DTW is the classic one of :func:`bench.metrics.curves.dtw_distance` (Euclidean local cost over the flattened
  ``J x 3`` frame, steps (1,0), (0,1), (1,1), no warping window), swept for one query against many gallery
  sequences at once (:func:`batch_dtw`). A classification computes that exact DTW only for the gallery
  sequences that can still be the nearest of their class or among the ``k`` nearest: every other one is ruled
  out by a lower bound, the same DTW over single-precision lower bounds of the frame distances (one matrix
  product per query; :class:`_Gallery` proves the bound). Predictions and ``class_scores`` are those of the
  brute-force classifier, bit for bit.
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


_COST_BLOCK = 1 << 19     # elements of the (candidates, N, M, D) frame-difference tensor formed at once (4 MB)
_U32 = 2.0 ** -24         # unit roundoff of float32
_MAX_REACH = 1e15         # centred frame norms up to this keep every float32 value of the bound finite
_MAX_STEPS = 100_000      # N + M up to this keep (1 + _U32) ** (N + M) below 1 + 1.01 (N + M) _U32
_BATCH = 32               # exact distances computed between two updates of the pruning thresholds
_LB_BLOCK = 2048          # gallery sequences bounded at once (float32 cells: N * M * 2048 * 4 bytes)


def _sweep(cost: np.ndarray) -> np.ndarray:
    """DTW ``(B,)`` of each candidate from its local costs ``cost (N, M, B)`` (candidates last), in cost's dtype.

    The anti-diagonal sweep of :func:`bench.metrics.curves.dtw_distance`: ``acc[i, j] = cost[i-1, j-1] +
    min(min(acc[i-1, j-1], acc[i-1, j]), acc[i, j-1])``, the same operations in the same order on the same
    values, so float64 costs give the bits of the textbook double loop. Only the last three diagonals are kept,
    each indexed by ``i``, with ``inf`` on the cells either side of its span (the grid's border).
    """
    n, m, b = cost.shape
    flat = cost.reshape(n * m, b)
    diags = np.full((3, n + 1, b), np.inf, dtype=cost.dtype)   # diagonal i + j = k lives in diags[k % 3]
    diags[0, 0] = 0.0                                          # acc[0, 0]
    tmp = np.empty((max(min(n, m), 1), b), dtype=cost.dtype)
    for k in range(2, n + m + 1):
        lo, hi = max(1, k - m), min(n, k - 1)
        cur, up, back = diags[k % 3], diags[(k - 1) % 3], diags[(k - 2) % 3]
        if hi >= lo:
            best = tmp[: hi - lo + 1]
            np.minimum(back[lo - 1:hi], up[lo - 1:hi], out=best)      # acc[i-1, j-1], acc[i-1, j]
            np.minimum(best, up[lo:hi + 1], out=best)                 # acc[i, j-1]
            start = (lo - 1) * m + (k - lo - 1)                       # cost cell (lo-1, k-lo-1); then i+1, j-1
            np.add(flat[start: start + (hi - lo) * (m - 1) + 1: max(m - 1, 1)], best, out=cur[lo:hi + 1])
        cur[lo - 1] = np.inf
        if hi < n:
            cur[hi + 1] = np.inf
    return diags[(n + m) % 3, n].copy()


def _local_cost(q: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``(N, M, G)`` Euclidean frame distances ``np.linalg.norm(q[i] - g[c, j])``, a few candidates at a time.

    The operations ``np.linalg.norm`` does on a real array (square, ``add.reduce`` over the contiguous ``D``
    axis, square root), in place, so each value has its bits however the gallery is cut.
    """
    n, m, d = q.shape[0], g.shape[1], q.shape[1]
    out = np.empty((n, m, g.shape[0]))
    tiled = np.tile(q, (1, m))[None]                                   # (1, N, M * D): q[i] beside every g[j]
    step = max(1, _COST_BLOCK // max(n * m * d, 1))
    for s in range(0, g.shape[0], step):
        block = g[s:s + step]
        diff = tiled - block.reshape(len(block), 1, m * d)               # (block, N, M * D)
        np.multiply(diff, diff, out=diff)
        sq = np.add.reduce(diff.reshape(len(block), n, m, d), axis=-1)   # (block, N, M)
        out[..., s:s + step] = np.sqrt(sq, out=sq).transpose(1, 2, 0)
    return out


def batch_dtw(query: np.ndarray, gallery: np.ndarray) -> np.ndarray:
    """DTW distances ``(G,)`` of ``query (N, D)`` to each of ``gallery (G, M, D)``; equals ``dtw_distance``.

    The anti-diagonal sweep of :func:`bench.metrics.curves.dtw_distance`, vectorised over the gallery.

    >>> batch_dtw(np.array([[0.0], [1], [2]]), np.array([[[0.0], [0], [1], [2]], [[1.0], [1], [1], [1]]]))
    array([0., 2.])
    """
    q = np.asarray(query, dtype=float)
    g = np.asarray(gallery, dtype=float)
    if q.ndim != 2 or g.ndim != 3 or q.shape[1] != g.shape[2]:
        raise MethodError(f"expected query (N, D) and gallery (G, M, D), got {q.shape} and {g.shape}")
    return _sweep(_local_cost(q, g))


class _Gallery:
    """A k-NN gallery ``seqs (G, M, D)`` with class indices ``targets (G,)``, and its pruned exact distances.

    The lower bound of a query ``q (N, D)``. Let ``c_ij = |q_i - g_j|`` (Euclidean, real arithmetic) and
    ``DTW`` the minimum over warping paths of the sum of ``c_ij`` along the path (at most ``N + M - 1`` cells).
    With ``mu`` the gallery's mean frame, ``x^ = float32(x - mu)``, so ``|x^ - (x - mu)| <= e_x = 1.1 u |x - mu|``
    (``u = 2**-24``), and ``n_x = |x^|**2`` (in float64, where products of float32 are exact).

    1. ``s_ij = float32 of (-2 q^_i) . g^_j + (1 - tau) n_qi + (1 - tau) n_gj``, one matrix product of ``D + 2``
       terms. Whatever order BLAS sums in, its error is at most ``gamma_(D+2) sum |terms|`` (``gamma_k ~ k u``)
       plus ``u (n_qi + n_gj)`` for storing the norms in float32, and ``sum |terms| <= 2 |q^_i| |g^_j| + n_qi +
       n_gj <= 2 (n_qi + n_gj)``; ``tau = 8 (D + 3) u`` is four times that, so ``s_ij <= |q^_i - g^_j|**2``.
    2. ``l_ij = float32 sqrt(max(s_ij, 0)) <= (1 + u) |q^_i - g^_j| <= (1 + u) (c_ij + e_qi + e_gj)``.
    3. The float32 sweep of ``l`` returns at most the float32 sum of ``l`` along the optimal path of ``DTW``
       (a min over predecessors only lowers, and float addition is monotone), and a float sum of ``L``
       non-negative terms is at most ``(1 + u)**L`` times the real one; so
       ``acc <= (1 + u)**(N+M+1) (DTW + (N + M) (E_q + E_g))``, ``E`` the largest ``e`` of query and gallery.
    4. The float64 DTW of :func:`batch_dtw` is at least ``(1 - (N + M + D) 2**-52) DTW``.
    Hence ``lb = acc (1 - 1e-6 (N + M + 8)) - (N + M) (1e-6 (R_q + R_g) + 1e-20)``, with ``R`` the largest
    centred frame norm (``R >= |x - mu|``) and ``1e-20`` covering float32 underflow, is at most the float64
    DTW: the two margins are fifteen times the ``1.01 (N + M + 1) u`` and ``1.1 u`` they cover (``(1 + u)**L <=
    1 + 1.01 L u`` while ``L <= _MAX_STEPS``). A candidate whose ``lb`` is above a float64 DTW already computed
    is strictly farther than that one, so it is skipped only where that cannot change an answer.
    """

    def __init__(self, seqs: np.ndarray, targets: np.ndarray, classes: int):
        self.seqs = seqs                        # (G, M, D) float64
        self.targets = targets                  # (G,) class index
        self.classes = classes
        g, m, d = seqs.shape
        self.mean = seqs.reshape(g * m, d).mean(axis=0)
        centred = seqs - self.mean
        self.reach = float(np.linalg.norm(centred, axis=-1).max())                     # R_g
        self.tau = 8 * (d + 3) * _U32
        self.usable = bool(np.isfinite(centred).all() and self.reach <= _MAX_REACH)
        self.grams: list[np.ndarray] = []       # per block of _LB_BLOCK sequences: (D + 2, M * block) float32
        for s in range(0, g if self.usable else 0, _LB_BLOCK):
            low = centred[s:s + _LB_BLOCK].astype(np.float32)
            gram = np.empty((d + 2, m, len(low)), dtype=np.float32)
            gram[:d] = low.transpose(2, 1, 0)
            gram[d] = 1.0
            gram[d + 1] = ((1 - self.tau) * np.square(low, dtype=np.float64).sum(axis=-1)).T
            self.grams.append(gram.reshape(d + 2, -1))

    def lower_bounds(self, q: np.ndarray) -> np.ndarray | None:
        """``(G,)`` float64 lower bounds of the DTW of ``q (N, D)`` to each sequence; None where not applicable."""
        _, m, d = self.seqs.shape
        if not (self.usable and q.ndim == 2 and q.shape[1] == d and 0 < len(q) and len(q) + m <= _MAX_STEPS):
            return None
        n = len(q)
        centred = q - self.mean
        reach = float(np.linalg.norm(centred, axis=-1).max())                          # R_q
        if not reach <= _MAX_REACH:                                                    # also false for NaN
            return None
        low = centred.astype(np.float32)
        a = np.empty((n, d + 2), dtype=np.float32)
        a[:, :d] = -2 * low
        a[:, d] = (1 - self.tau) * np.square(low, dtype=np.float64).sum(axis=-1)
        a[:, d + 1] = 1.0
        acc = np.empty(len(self.seqs))
        for s, gram in zip(range(0, len(acc), _LB_BLOCK), self.grams):
            cells = a @ gram                                                           # (N, M * block) float32
            np.maximum(cells, 0, out=cells)
            np.sqrt(cells, out=cells)
            acc[s:s + _LB_BLOCK] = _sweep(cells.reshape(n, m, -1))
        steps = n + m
        return acc * (1 - 1e-6 * (steps + 8)) - steps * (1e-6 * (reach + self.reach) + 1e-20)

    def distances(self, query: np.ndarray, k: int) -> np.ndarray:
        """``(G,)`` DTW distances of ``query (N, D)``: those of :func:`batch_dtw` (same bits) for every sequence
        that can be among the ``k`` nearest (order: distance, then index) or the nearest of its class; ``inf``
        for the others, each of which is provably farther than ``k`` computed ones and than one of its class."""
        q = np.asarray(query, dtype=float)
        lb = self.lower_bounds(q) if np.isfinite(q).all() else None
        if lb is None:
            return batch_dtw(q, self.seqs)
        dist = np.full(len(lb), np.inf)
        done = np.zeros(len(lb), dtype=bool)
        best = np.full(self.classes, np.inf)                   # smallest computed distance per class
        order = np.argsort(lb, kind="stable")
        _, first = np.unique(self.targets[order], return_index=True)
        todo = np.union1d(order[first], order[:k])             # each class's most promising sequence, the k overall
        while todo.size:
            dist[todo] = batch_dtw(q, self.seqs[todo])
            done[todo] = True
            np.minimum.at(best, self.targets[todo], dist[todo])
            kth = np.partition(dist[done], k - 1)[k - 1] if done.sum() >= k else np.inf
            rest = order[~done[order]]
            ruled_out = (lb[rest] > best[self.targets[rest]]) & (lb[rest] > kth)
            todo = rest[~ruled_out][:_BATCH]                     # smallest bounds first
        return dist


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
        self._index: _Gallery | None = None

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
        self._index = _Gallery(self._gallery, self._targets, len(self.classes))

    def _classify(self, ep: Episode) -> Prediction:
        if ep.skeleton.name != self.skeleton_name:
            raise MethodError(f"{self.name}: episode {ep.id!r} uses layout {ep.skeleton.name!r}, the gallery "
                              f"holds {self.skeleton_name!r}")
        return self._decide(ep.id, self._index.distances(self._sequence(ep), self.config.k))

    def _decide(self, episode_id: str, dist: np.ndarray) -> Prediction:
        """The prediction from the DTW distances ``dist (G,)`` to the gallery (``inf``: ruled out, see
        :meth:`_Gallery.distances`): the vote of the ``k`` nearest, minus each class's nearest as its score."""
        near = np.argsort(dist, kind="stable")[: self.config.k]
        votes = np.bincount(self._targets[near], minlength=len(self.classes))
        tied = np.flatnonzero(votes == votes.max())
        label = next(int(t) for t in self._targets[near] if t in tied)      # nearest of the tied classes
        nearest = np.full(len(self.classes), np.inf)
        np.minimum.at(nearest, self._targets, dist)                          # (C,) closest per class
        return Prediction(episode_id=episode_id, label=self.classes[label], class_scores=-nearest)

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
