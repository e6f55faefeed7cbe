"""Classical action references: majority class and k-NN under DTW."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bench.methods.action_refs import KnnDTW, KnnDTWConfig, Majority, _Gallery, batch_dtw
from bench.sim.simulate import simulate_episodes
from bench.core.errors import ConfigError, MethodError
from bench.metrics.curves import dtw_distance
from bench.geometry.skeletons import KARD15
from bench.core.types import Episode


@pytest.fixture(scope="module")
def eps():
    return simulate_episodes("kard", subjects=2, reps=2, seed=0,
                             classes=("High arm wave", "Bend", "Forward Kick", "Walk"))


def _ep(eid: str, label: str) -> Episode:
    return Episode(id=eid, dataset="toy", subject="s", fps=30.0, skeleton=KARD15, labels={"action": label},
                   joints3d=np.zeros((3, 15, 3)))


def test_majority_predicts_the_most_frequent_training_class():
    train = [_ep("a", "wave"), _ep("b", "wave"), _ep("c", "bend"), _ep("d", "kick")]
    m = Majority()
    m.fit(train, "action")
    preds = m.predict([_ep("t1", "bend"), _ep("t2", "kick")])
    assert [p.label for p in preds] == ["wave", "wave"]
    np.testing.assert_allclose(preds[0].class_scores, [0.25, 0.25, 0.5])      # bend, kick, wave
    assert m.latency_step(train[0])() == "wave"


def test_majority_ties_go_to_the_first_sorted_class():
    m = Majority()
    m.fit([_ep("a", "b"), _ep("b", "a")], "action")
    assert m.predict([_ep("t", "b")])[0].label == "a"


def test_batch_dtw_equals_the_reference():
    rng = np.random.default_rng(0)
    q, g = rng.normal(size=(7, 4)), rng.normal(size=(5, 9, 4))
    np.testing.assert_allclose(batch_dtw(q, g), [dtw_distance(q, x) for x in g], rtol=1e-12)
    with pytest.raises(MethodError, match="expected query"):
        batch_dtw(q, g[..., :3])


def test_batch_dtw_is_the_textbook_double_loop_bit_for_bit():
    rng = np.random.default_rng(3)
    for n, m, g in [(1, 1, 2), (1, 6, 3), (6, 1, 3), (4, 9, 5), (9, 4, 5), (30, 30, 40)]:
        q, gal = rng.normal(size=(n, 5)), rng.normal(size=(g, m, 5))
        cost = np.linalg.norm(q[None, :, None, :] - gal[:, None, :, :], axis=-1)   # (G, N, M)
        acc = np.full((g, n + 1, m + 1), np.inf)
        acc[:, 0, 0] = 0.0
        for i in range(1, n + 1):
            for j in range(1, m + 1):
                best = np.minimum(np.minimum(acc[:, i - 1, j - 1], acc[:, i - 1, j]), acc[:, i, j - 1])
                acc[:, i, j] = cost[:, i - 1, j - 1] + best
        assert np.array_equal(batch_dtw(q, gal), acc[:, n, m])
        assert np.array_equal(batch_dtw(q, gal[::-1])[::-1], acc[:, n, m])          # whatever the batch


def _walks(rng, g: int, m: int, d: int, scale: float) -> np.ndarray:
    """``(g, m, d)`` random walks around a few prototypes, so same-class distances are close."""
    protos = np.cumsum(rng.normal(size=(4, m, d)), axis=1)
    return scale * (protos[rng.integers(0, 4, g)] + 0.3 * rng.normal(size=(g, m, d)))


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e6])
@pytest.mark.parametrize("k", [1, 2, 5])
def test_pruned_distances_decide_like_all_distances(scale, k):
    rng = np.random.default_rng(int(scale * 7) % 97 + k)
    seqs = _walks(rng, 240, 12, 6, scale)
    seqs[100:110] = seqs[0:10]                       # identical sequences: ties, broken by index
    targets = rng.integers(0, 7, len(seqs))
    gallery = _Gallery(seqs, targets, 7)
    pruned = 0
    for query in [_walks(rng, 1, 9, 6, scale)[0] for _ in range(4)] + [seqs[3], seqs[105]]:
        full = batch_dtw(query, seqs)
        lb = gallery.lower_bounds(query)
        assert (lb <= full).all()                    # a lower bound of the float64 DTW
        dist = gallery.distances(query, k)
        kept = np.isfinite(dist)
        assert np.array_equal(dist[kept], full[kept])                                 # same bits
        assert np.array_equal(np.argsort(dist, kind="stable")[:k], np.argsort(full, kind="stable")[:k])
        mins = [np.full(7, np.inf), np.full(7, np.inf)]
        np.minimum.at(mins[0], targets, dist)
        np.minimum.at(mins[1], targets, full)
        assert np.array_equal(mins[0], mins[1])
        pruned += int((~kept).sum())
    assert pruned > 0.5 * 6 * len(seqs)              # the bound does the work


@pytest.mark.parametrize("k", [1, 2, 4, 9])
def test_pruning_decides_exactly_with_any_valid_bound(k):
    # looser bounds than the real one (some equal to the distance itself) put the k nearest outside the first
    # candidates, so the k-th rule, the class rule and strict comparisons all decide the answer
    rng = np.random.default_rng(40 + k)
    seqs = _walks(rng, 150, 10, 4, 1.0)
    seqs[70:80] = seqs[0:10]                         # twins of one class: equal distances to every query
    targets = rng.integers(0, 3, len(seqs))
    targets[70:80] = targets[0:10]
    gallery = _Gallery(seqs, targets, 3)
    for trial in range(40):
        twin = seqs[rng.integers(0, 10)] + rng.normal(0, 0.05, seqs.shape[1:])
        query = twin if trial % 2 else _walks(rng, 1, 10, 4, 1.0)[0]
        full = batch_dtw(query, seqs)
        loose = full * np.where(rng.random(len(seqs)) < 0.3, 1.0, rng.uniform(0.5, 1.0, len(seqs)))
        gallery.lower_bounds = lambda q, b=loose: b
        dist = gallery.distances(query, k)
        assert np.array_equal(np.argsort(dist, kind="stable")[:k], np.argsort(full, kind="stable")[:k])
        mins = [np.full(3, np.inf), np.full(3, np.inf)]
        np.minimum.at(mins[0], targets, dist)
        np.minimum.at(mins[1], targets, full)
        assert np.array_equal(mins[0], mins[1])


def test_pruning_falls_back_to_all_distances_where_the_bound_does_not_apply():
    rng = np.random.default_rng(5)
    seqs = _walks(rng, 30, 8, 3, 1.0)
    gallery = _Gallery(seqs, rng.integers(0, 3, 30), 3)
    query = _walks(rng, 1, 8, 3, 1.0)[0]
    query[2, 1] = np.nan
    assert np.array_equal(gallery.distances(query, 1), batch_dtw(query, seqs), equal_nan=True)
    far = _Gallery(seqs * 1e20, np.zeros(30, dtype=int), 1)     # beyond float32: no bound, every distance
    assert far.lower_bounds(seqs[0] * 1e20) is None
    assert np.array_equal(far.distances(seqs[0] * 1e20, 1), batch_dtw(seqs[0] * 1e20, seqs * 1e20))


def _brute_force(model: KnnDTW, ep: Episode):
    """The classifier as it was: every gallery distance by batch_dtw, then the same vote."""
    return model._decide(ep.id, batch_dtw(model._sequence(ep), model._gallery))


@pytest.mark.parametrize("k", [1, 2, 3, 6])
def test_knn_dtw_equals_the_brute_force_classifier(eps, k):
    rng = np.random.default_rng(k)
    noisy = [replace(e, id=f"{e.id}-n{r}", joints3d=e.joints3d + rng.normal(0, 0.02, e.joints3d.shape))
             for r in range(3) for e in eps]
    twins = [replace(e, id=f"{e.id}-twin", labels={"action": "Walk"}) for e in eps[:5]]   # same data, other label
    train = eps[::2] + noisy[::2] + twins
    test = eps[1::2] + noisy[1::2] + eps[:3] + twins[:2]        # with exact copies of training sequences
    model = KnnDTW(KnnDTWConfig(k=k))
    model.fit(train, "action")
    for ep, pred in zip(test, model.predict(test)):
        ref = _brute_force(model, ep)
        assert pred.label == ref.label
        assert np.array_equal(pred.class_scores, ref.class_scores)


def test_knn_dtw_recognises_its_own_training_set(eps):
    m = KnnDTW()
    m.fit(eps, "action")
    preds = m.predict(eps)
    assert [p.label for p in preds] == [e.labels["action"] for e in eps]      # distance 0 to itself
    assert all(p.class_scores.shape == (4,) and p.class_scores.max() == pytest.approx(0.0) for p in preds)
    m.latency_step(eps[0])()


def test_knn_dtw_beats_majority_across_subjects(eps):
    train = [e for e in eps if e.subject == "s01"]
    test = [e for e in eps if e.subject == "s02"]
    accs = {}
    for method in (KnnDTW(KnnDTWConfig(k=1)), Majority()):
        method.fit(train, "action")
        accs[method.name] = np.mean([p.label == e.labels["action"] for p, e in zip(method.predict(test), test)])
    print(accs)
    assert accs["knn-dtw"] > accs["majority"]


@pytest.mark.parametrize("kwargs, match", [({"k": 0}, "k must"), ({"frames": 1}, "frames"),
                                           ({"mirror": 1}, "mirror")])
def test_knn_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        KnnDTWConfig(**kwargs)


def test_errors():
    with pytest.raises(MethodError, match="before fit"):
        KnnDTW().predict([_ep("a", "x")])
    with pytest.raises(MethodError, match="before fit"):
        Majority().predict([_ep("a", "x")])
    with pytest.raises(ConfigError, match="action"):
        Majority().fit([_ep("a", "x")], "fusion")
    with pytest.raises(MethodError, match="at least one"):
        KnnDTW().fit([], "action")
