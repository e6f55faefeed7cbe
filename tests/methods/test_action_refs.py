"""Classical action references: majority class and k-NN under DTW."""

from __future__ import annotations

import numpy as np
import pytest

from bench.methods.action_refs import KnnDTW, KnnDTWConfig, Majority, batch_dtw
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
