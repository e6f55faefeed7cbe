"""Speed of one `knn-dtw` classification: the pruned exact k-NN against the unpruned anti-diagonal DTW it replaced.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python -m pytest benchmarks/test_dtw_speed.py --benchmark-only -s``

Data, all real folds of the simulated sets, nothing synthesised:

- per sequence: kard-sim's first leave-one-subject-out fold, 486 training takes and their mirrored copies
  (972 gallery sequences of 30 frames x 45 coordinates, 18 classes), its 54 test takes as queries;
- growth: galleries of 5, 50 and 500 kard-sim takes drawn with a fixed seed (10, 100 and 1,000 sequences with
  the mirrored copies), queried by 10 takes drawn outside them;
- identity: the first fold of every split of every registered action dataset whose episodes carry 3-D joints.

``_OldKnnDTW`` below is the classifier as it was (every distance from the ``(G, N, M, D)`` cost tensor and the
fancy-indexed sweep); every test asserts that the new one gives its labels and ``class_scores`` bit for bit.
Under ``--benchmark-disable`` only those checks run and no figure is stated.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np
import pytest

from bench.core.errors import DatasetError
from bench.core.types import Episode, Prediction
from bench.datasets.registry import datasets
from bench.methods.action_refs import KnnDTW
from bench.tasks import task_impl

GOAL_MS = 10.0


def _old_batch_dtw(query: np.ndarray, gallery: np.ndarray) -> np.ndarray:
    """``batch_dtw`` as it was: the whole ``(G, N, M, D)`` difference tensor, then a fancy-indexed sweep."""
    q = np.asarray(query, dtype=float)
    g = np.asarray(gallery, dtype=float)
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


class _OldKnnDTW(KnnDTW):
    """``KnnDTW`` classifying as it did before pruning: all ``G`` distances, every time, by the old sweep."""

    def _classify(self, ep: Episode) -> Prediction:
        return self._decide(ep.id, _old_batch_dtw(self._sequence(ep), self._gallery))   # the vote is unchanged


def _assert_identical(new: Sequence[Prediction], old: Sequence[Prediction]) -> None:
    assert len(new) == len(old)
    for a, b in zip(new, old):
        assert a.episode_id == b.episode_id and a.label == b.label, (a.episode_id, a.label, b.label)
        assert np.array_equal(a.class_scores, b.class_scores), a.episode_id


def _fitted(train: Sequence[Episode]) -> tuple[KnnDTW, _OldKnnDTW]:
    new, old = KnnDTW(), _OldKnnDTW()
    new.fit(train, "action")
    old.fit(train, "action")
    return new, old


@pytest.fixture(scope="module")
def kard_fold() -> tuple[list[Episode], list[Episode]]:
    task = task_impl("action")
    train, test = datasets.get("kard-sim")().folds("loso")[0]
    return task.prepare(train, seed=0), task.prepare(test, seed=0)


def test_per_sequence(benchmark, perf, best_of, kard_fold) -> None:
    train, test = kard_fold
    new, old = _fitted(train)
    _assert_identical(new.predict(test), old.predict(test))
    t_old = best_of(lambda: old.predict(test[:6]), 2) / 6
    benchmark.pedantic(new.predict, args=(test,), rounds=10, iterations=1, warmup_rounds=1)
    if benchmark.stats is None:   # --benchmark-disable: identity checked above, nothing timed
        return
    t_new = benchmark.stats.stats.min / len(test)
    ms, ratio = t_new * 1e3, t_old / t_new
    g = len(new._gallery)
    benchmark.extra_info.update(ms_per_sequence=ms, old_ms_per_sequence=t_old * 1e3, ratio=ratio, gallery=g)
    print(f"\nknn-dtw, one classification (kard-sim loso fold 0, {g} gallery sequences, best of runs):"
          f"\n  pruned exact k-NN   {ms:8.2f} ms (goal < {GOAL_MS:.0f} ms)"
          f"\n  old, unpruned       {t_old * 1e3:8.2f} ms   ratio {ratio:6.1f}x")
    what = f"`knn-dtw` one classification (kard-sim loso fold 0, {g} gallery sequences of 30 frames)"
    perf.figure("dtw.knn_per_sequence", ms, unit="ms", better="lower", goal=GOAL_MS, floor=20.0, what=what,
                reference=f"old: {t_old * 1e3:.0f} ms", section="action")
    perf.figure("dtw.knn_ratio", ratio, unit="x", goal=15.0, floor=6.0, what=what,
                reference="the unpruned anti-diagonal DTW", section="action", detail={"old_ms": t_old * 1e3})


def test_growth(benchmark, perf, best_of) -> None:
    """Time per classification against gallery size (10 / 100 / 1,000 sequences, the module docstring's draw)."""
    eps = task_impl("action").prepare(datasets.get("kard-sim")().episodes(), seed=0)
    draw = np.random.default_rng(0).permutation(len(eps))
    queries = [eps[i] for i in draw[:10]]
    sizes, seconds = (10, 100, 1000), []
    for size in sizes:
        new, old = _fitted([eps[i] for i in draw[10:10 + size // 2]])
        assert len(new._gallery) == size
        _assert_identical(new.predict(queries), old.predict(queries))
        seconds.append(best_of(lambda: new.predict(queries), 5) / len(queries))
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)     # timed above, best of 5 each
    if benchmark.stats is None:
        return
    print("\nknn-dtw, one classification against gallery size: "
          + ", ".join(f"{n}: {s * 1e3:.2f} ms" for n, s in zip(sizes, seconds)))
    perf.table("dtw.growth", what="`knn-dtw` classification time against gallery size (kard-sim takes and "
               "their mirrored copies)", size="gallery sequences", sizes=sizes, seconds=seconds,
               section="action", growth="sub-linear: the bound is one matrix product over the gallery, the "
               "exact DTW about one sequence per class")


def _action_splits() -> list[tuple[str, str | None]]:
    """``(dataset, split)`` for every split of every registered action dataset; split None where it won't load."""
    out: list[tuple[str, str | None]] = []
    for name in datasets:
        if "action" not in (getattr(datasets.get(name), "tasks", None) or ()):
            continue
        try:
            out += [(name, split) for split in datasets.get(name)().split_protocols()]
        except DatasetError:
            out.append((name, None))
    return out


@pytest.mark.parametrize("name, split", _action_splits())
def test_identical_on_action_datasets(benchmark, name: str, split: str | None) -> None:
    """The first fold of each split: the same labels and class_scores as the old classifier, every test take."""
    if split is None:
        pytest.skip(f"{name}: no data here")
    train, test = datasets.get(name)().folds(split)[0]
    if any(ep.joints3d is None for ep in (*train, *test)):
        pytest.skip(f"{name}: episodes without 3-D joints")
    task = task_impl("action")
    train, test = task.prepare(train, seed=0), task.prepare(test, seed=0)
    new, old = _fitted(train)
    t = time.perf_counter()
    reference = old.predict(test)
    t_old = time.perf_counter() - t
    ours = benchmark.pedantic(new.predict, args=(test,), rounds=1, iterations=1)
    _assert_identical(ours, reference)
    benchmark.extra_info.update(episodes=len(test), gallery=len(new._gallery), old_s=t_old)
    print(f"\n{name} {split} fold 0: {len(test)} test takes identical, gallery {len(new._gallery)}, "
          f"old {t_old:.2f} s")
