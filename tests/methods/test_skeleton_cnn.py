"""skeleton-cnn (paper 003): pre-processing, entropy joint selection, the 17-layer network, training contract."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from bench.methods.skeleton_cnn import SkeletonCNN, SkeletonCNNConfig
from bench.methods.skeleton_cnn.preprocess import (bone_parents, feature_tensor, gaussian_entropy, mirror, normalise,
                                                     prepare_sequence, resample, select_joints)
from bench.sim.simulate import simulate_episodes
from bench.core.errors import ConfigError, MethodError
from bench.geometry.skeletons import CAD60, COCO17, KARD15
from bench.core.types import Episode

TOY = TOY_BASE = SkeletonCNNConfig(epochs=6, width=0.125)
WAVES = ("Horizontal arm wave", "High arm wave", "Two hand wave")


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path / "ckpt"))


@pytest.fixture(scope="module")
def toy_eps():
    return simulate_episodes("kard", subjects=2, reps=2, seed=0, classes=("High arm wave", "Bend", "Forward Kick"))


def _episode(joints: np.ndarray, skeleton=KARD15, label="x", eid="e") -> Episode:
    return Episode(id=eid, dataset="toy", subject="s", fps=30.0, skeleton=skeleton, labels={"action": label},
                   joints3d=joints)


# --------------------------------------------------------------------------------------- pre-processing
def test_gaussian_entropy_matches_eq1():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(200, 2, 3))
    var = x.var(axis=0)                       # Eq. 2: population variance over the N frames
    expected = (0.5 * (np.log(2 * np.pi * var) + 1)).sum(axis=1)
    np.testing.assert_allclose(gaussian_entropy(x), expected)


def test_selection_picks_the_joints_that_move():
    t = np.linspace(0, 2 * np.pi, 60)
    base = np.tile(np.arange(15, dtype=float)[None, :, None] * 0.1, (60, 1, 3))    # a still body
    seqs = []
    for amp in (0.3, 0.4):
        s = base.copy()
        hand, elbow = KARD15.index("RightHand"), KARD15.index("RightElbow")
        s[:, hand, 1] += amp * np.sin(t)
        s[:, elbow, 1] += 0.5 * amp * np.sin(t)
        seqs.append(s + 1e-4 * np.random.default_rng(1).normal(size=s.shape))
    joints, votes, _ = select_joints(seqs, 2)
    assert joints == tuple(sorted((KARD15.index("RightHand"), KARD15.index("RightElbow"))))
    assert votes[list(joints)].tolist() == [2, 2]


def test_selection_on_simulated_waving_keeps_the_hands(toy_eps):
    eps = simulate_episodes("kard", subjects=2, reps=1, seed=0, classes=WAVES)
    seqs = [prepare_sequence(ep, 30).positions for ep in eps]
    joints, _, _ = select_joints(seqs, 5)
    names = {KARD15.joints[j] for j in joints}
    assert {"RightHand", "LeftHand"} & names, names
    assert "Torso" not in names


def test_mirror_swaps_sides_and_is_an_involution():
    x = np.random.default_rng(0).normal(size=(4, 15, 3))
    m = mirror(x, KARD15)
    r, l = KARD15.index("RightHand"), KARD15.index("LeftHand")
    np.testing.assert_allclose(m[:, l, 0], -x[:, r, 0])
    np.testing.assert_allclose(m[:, l, 1:], x[:, r, 1:])
    np.testing.assert_allclose(mirror(m, KARD15), x)


def test_prepare_is_torso_relative_height_normalised_and_resampled():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(47, 15, 3)) + np.array([3.0, 1.0, 2.0])
    x[5, 3] = np.nan                                       # a Kinect dropout
    ep = _episode(x)
    p = prepare_sequence(ep, 30)
    assert p.positions.shape == (30, 15, 3) and p.angles.shape == (30, 15, 3)
    assert np.isfinite(p.positions).all()
    assert 0.0 <= p.positions[..., 1].min() and p.positions[..., 1].max() <= 1.0
    exact = prepare_sequence(_episode(x[:30]), 30).positions          # 30 frames in: no resampling
    assert exact[..., 1].min() == pytest.approx(0.0) and exact[..., 1].max() == pytest.approx(1.0)
    assert ((p.angles >= 0) & (p.angles <= 1)).all()
    # translating the whole sequence changes nothing (torso-relative)
    q = prepare_sequence(_episode(x + 5.0), 30)
    np.testing.assert_allclose(q.positions, p.positions, atol=1e-9)
    assert feature_tensor(p, (0, 1, 2, 3, 4), "position+angles").shape == (6, 5, 30)
    assert feature_tensor(p, (0, 1, 2, 3, 4), "position").shape == (3, 5, 30)


def test_normalise_and_resample_toy():
    x = np.zeros((2, 2, 3))
    x[1, 1] = [1.0, 2.0, 0.5]
    n = normalise(x)
    np.testing.assert_allclose(n[1, 1], [0.5, 1.0, 0.25])
    np.testing.assert_allclose(resample(np.array([0.0, 1.0]), 3), [0.0, 0.5, 1.0])


@pytest.mark.parametrize("skeleton", [CAD60, KARD15, COCO17], ids=lambda s: s.name)
def test_bone_tree_covers_every_layout(skeleton):
    parents = bone_parents(skeleton)
    assert (parents == -1).sum() >= 1 and (parents >= -1).all()


def test_missing_joints_are_reported():
    ep = Episode(id="e", dataset="toy", subject="s", fps=30.0, skeleton=KARD15, labels={"action": "x"})
    with pytest.raises(MethodError, match="no joints3d"):
        prepare_sequence(ep, 30)


# ---------------------------------------------------------------------------------------------- network
def test_network_has_the_papers_17_layers_and_1024_features():
    torch = pytest.importorskip("torch")
    from bench.methods.skeleton_cnn.network import SkeletonCNNNet, flattened_size

    assert flattened_size(5, 30, 256) == 1024
    net = SkeletonCNNNet(7).eval()
    convs = [m for m in net.modules() if isinstance(m, torch.nn.Conv2d)]
    dense = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    assert [c.out_channels for c in convs] == [32, 64, 128, 256, 256, 256, 256]
    assert [c.kernel_size for c in convs] == [(3, 3), (5, 5)] + [(3, 3)] * 5
    assert [d.out_features for d in dense] == [256, 128, 64, 7] and dense[0].in_features == 1024
    # input + 7 conv + 4 pool + flatten + 3 fc + output = 17
    from bench.methods.skeleton_cnn.network import SamePool
    pools = [m for m in net.modules() if isinstance(m, SamePool)]
    assert 1 + len(convs) + len(pools) + 1 + len(dense) == 17
    with torch.no_grad():
        assert net(torch.zeros(2, 6, 5, 30)).shape == (2, 7)
    assert float(net.elastic_net().detach()) > 0


# --------------------------------------------------------------------------------------------- training
def test_fit_predict_shapes_and_loss_decreases(toy_eps):
    m = SkeletonCNN(TOY, seed=0)
    m.fit(toy_eps, "action")
    assert m.losses[-1] < m.losses[0]
    assert len(m.joints) == 5
    preds = m.predict(toy_eps[:4])
    assert [p.episode_id for p in preds] == [e.id for e in toy_eps[:4]]
    for p in preds:
        assert p.class_scores.shape == (3,) and p.class_scores.sum() == pytest.approx(1.0, abs=1e-5)
        assert p.label in m.classes
    module, shape = m.torch_model()
    assert shape == (1, 6, 5, 30)
    m.latency_step(toy_eps[0])()


def test_determinism_and_checkpoint_reuse(toy_eps, tmp_path):
    TOY = replace(TOY_BASE, epochs=3)
    a = SkeletonCNN(TOY, seed=3)
    a.use_cache = False
    a.fit(toy_eps, "action")
    b = SkeletonCNN(TOY, seed=3)
    b.fit(toy_eps, "action")                  # trains again (a did not write) and writes the cache
    assert not b.loaded_from_cache
    pa = np.stack([p.class_scores for p in a.predict(toy_eps)])
    pb = np.stack([p.class_scores for p in b.predict(toy_eps)])
    np.testing.assert_array_equal(pa, pb)
    c = SkeletonCNN(TOY, seed=3)
    c.fit(toy_eps, "action")
    assert c.loaded_from_cache and c.losses == b.losses
    np.testing.assert_array_equal(np.stack([p.class_scores for p in c.predict(toy_eps)]), pb)
    # another seed is another cell
    d = SkeletonCNN(TOY, seed=4)
    d.fit(toy_eps, "action")
    assert not d.loaded_from_cache
    # save / load round trip
    b.save(tmp_path / "m.pt")
    e = SkeletonCNN(seed=0)
    e.load(tmp_path / "m.pt")
    assert e.config == TOY and e.joints == b.joints
    np.testing.assert_array_equal(np.stack([p.class_scores for p in e.predict(toy_eps)]), pb)


@pytest.mark.parametrize("layout", ["cad60", "coco17"])
def test_other_layouts(layout):
    eps = simulate_episodes("cad60", subjects=1, reps=2, seed=0, layout=layout,
                            classes=("talking on the phone", "drinking water"))
    m = SkeletonCNN(replace(TOY, epochs=1), seed=0)
    m.fit(eps, "action")
    assert len(m.predict(eps)) == len(eps)
    other = simulate_episodes("kard", subjects=1, reps=1, seed=0, classes=("Bend",))
    with pytest.raises(MethodError, match="layout"):
        m.predict(other)


@pytest.mark.parametrize("kwargs, match", [
    ({"joints": 0}, "joints"), ({"frames": 1.5}, "frames"), ({"batch_size": 1}, "batch_size"),
    ({"attributes": "xyz"}, "attributes"), ({"width": 0}, "width"), ({"lr_final": 1.0}, "lr_final"),
    ({"fc_dropout": 1.0}, "fc_dropout"), ({"mirror": "yes"}, "mirror"), ({"bn_momentum": -0.1}, "bn_momentum"),
])
def test_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        SkeletonCNNConfig(**kwargs)


def test_full_preset_is_the_paper():
    full = SkeletonCNNConfig.full()
    assert (full.width, full.epochs, full.batch_size, full.lr, full.lr_final, full.joints, full.frames) == \
        (1.0, 2000, 30, 1e-3, 1e-5, 5, 30)


def test_errors_before_fit_and_on_bad_task(toy_eps):
    m = SkeletonCNN(TOY)
    with pytest.raises(MethodError, match="before fit"):
        m.predict(toy_eps[:1])
    with pytest.raises(ConfigError, match="action"):
        m.fit(toy_eps, "fusion")
    with pytest.raises(ConfigError, match="joints"):
        SkeletonCNN(replace(TOY, joints=16)).fit(toy_eps, "action")


def test_import_does_not_pull_torch():
    code = ("import sys, bench.methods.skeleton_cnn, bench.methods.action_refs; "
            "assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------------------------- learnability
def test_beats_majority_on_simulated_kard():
    """Leave-two-subjects-out on simulated KARD (18 classes): the default config against the references."""
    from bench.methods.action_refs import KnnDTW, Majority

    eps = simulate_episodes("kard", subjects=4, reps=2, seed=0)
    test_subjects = {"s03", "s04"}
    train = [e for e in eps if e.subject not in test_subjects]
    test = [e for e in eps if e.subject in test_subjects]

    def acc(method) -> float:
        method.fit(train, "action")
        return float(np.mean([p.label == e.labels["action"] for p, e in zip(method.predict(test), test)]))

    majority, knn, cnn = acc(Majority()), acc(KnnDTW()), acc(SkeletonCNN(seed=0))
    print(f"accuracy on s03+s04: majority {majority:.3f}, knn-dtw {knn:.3f}, skeleton-cnn {cnn:.3f}")
    assert cnn > majority and knn > majority
