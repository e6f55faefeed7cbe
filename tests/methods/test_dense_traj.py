"""Dense trajectories (paper 002 section 4): tracking, descriptors, kernels, encodings, the method end to end."""

from __future__ import annotations

import io
import json
import math
from dataclasses import replace

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from bench.methods.dense_traj import DenseTrajConfig, DTBoVW, DTFisher, DTVLAD  # noqa: E402
from bench.methods.dense_traj.boxes import inside_box, subject_boxes  # noqa: E402
from bench.methods.dense_traj.descriptors import channel_dims  # noqa: E402
from bench.methods.dense_traj.encodings import bovw, fisher_vector, fit_gmm, kmeans, vlad  # noqa: E402
from bench.methods.dense_traj.svm import (OneVsAllSVM, channel_means, chi2_distance, linear_kernel,  # noqa: E402
                                            multichannel_kernel)
from bench.methods.dense_traj.tracking import DenseTracker, TrackParams, extract  # noqa: E402
from bench.core.errors import ConfigError, MethodError  # noqa: E402

# ------------------------------------------------------------------------------------------------ toy video


def _blob_video(vx: float, vy: float, T: int = 24, size=(160, 120), seed: int = 0) -> np.ndarray:
    """A textured 36x36 square moving at (vx, vy) px/frame over a flat background: (T, H, W) float32."""
    W, H = size
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.uniform(0, 255, (36, 36)).astype(np.float32), (0, 0), 1.5)
    out = np.full((T, H, W), 100.0, np.float32)
    for t in range(T):
        m = np.float32([[1, 0, 40 + vx * t], [0, 1, 30 + vy * t]])
        canvas = cv2.warpAffine(tex, m, (W, H), flags=cv2.INTER_LINEAR, borderValue=-1)
        out[t] = np.where(canvas >= 0, canvas, 100.0)
    return out


def test_trajectories_follow_a_moving_blob():
    tr = extract(_blob_video(2.0, 1.0), TrackParams(scales=1))
    assert len(tr) > 10
    step = np.diff(tr.points, axis=1)                                   # (N, L, 2)
    np.testing.assert_allclose(step.mean(axis=(0, 1)), [2.0, 1.0], atol=0.15)
    assert np.abs(step - [2.0, 1.0]).max() < 1.0
    # every trajectory starts on the 36 px blob or its edge (the static background is pruned)
    rel = tr.points[:, 0] - (np.array([40.0, 30.0]) + np.outer(tr.start, [2.0, 1.0]))
    assert (rel >= -5).all() and (rel <= 36 + 5).all()


def test_static_video_gives_no_trajectories():
    assert len(extract(_blob_video(0.0, 0.0), TrackParams(scales=1))) == 0


def test_pruning_of_static_erratic_and_wild_paths():
    t = DenseTracker(TrackParams(), 64, 64)
    L = 15
    steady = np.stack([np.arange(L + 1) * 1.0, np.zeros(L + 1)], 1)
    static = np.full((L + 1, 2), 5.0) + 0.1 * np.arange(L + 1)[:, None]
    erratic = np.zeros((L + 1, 2))
    erratic[8:, 0] = 40.0                                               # one 40 px jump, nothing else
    wild = np.stack([np.arange(L + 1) * 30.0, np.zeros(L + 1)], 1)      # std of x > 50 px
    np.testing.assert_array_equal(t._valid(np.stack([steady, static, erratic, wild])), [True, False, False, False])


def test_descriptor_dimensions_match_wang_et_al():
    assert channel_dims(15) == {"traj": 30, "hog": 96, "hof": 108, "mbhx": 96, "mbhy": 96, "mbh": 192}
    tr = extract(_blob_video(2.0, 0.0), TrackParams(scales=2))
    assert {k: v.shape[1] for k, v in tr.desc.items()} == {"traj": 30, "hog": 96, "hof": 108, "mbh": 192}
    assert tr.points.shape[1:] == (16, 2)
    assert all(np.isfinite(v).all() for v in tr.desc.values())


@pytest.mark.parametrize("v, bin_", [((2.0, 0.0), 0), ((0.0, 2.0), 2), ((-2.0, 0.0), 4)])
def test_hof_bins_follow_the_flow_direction(v, bin_):
    tr = extract(_blob_video(*v), TrackParams(scales=1))
    hof = tr.desc["hof"].reshape(len(tr), 3, 4, 9).mean(axis=(0, 1, 2))   # (9,) bins, last = zero bin
    assert int(np.argmax(hof[:8])) == bin_


def test_trajectory_descriptor_is_normalised_displacement():
    tr = extract(_blob_video(2.0, 1.0), TrackParams(scales=1))
    d = tr.desc["traj"].reshape(len(tr), 15, 2)
    np.testing.assert_allclose(np.linalg.norm(d, axis=2).sum(1), 1.0, atol=1e-5)
    np.testing.assert_allclose(d.mean((0, 1)), np.array([2.0, 1.0]) / (15 * math.hypot(2, 1)), atol=2e-3)


# ------------------------------------------------------------------------------------------ kernels, SVM


def test_chi2_distance_by_hand_and_kernel_properties():
    a = np.array([[0.5, 0.5, 0.0]])
    b = np.array([[0.25, 0.25, 0.5]])
    # 1/2 * (0.0625/0.75 * 2 + 0.25/0.5) = 1/2 * (1/6 + 1/2) = 1/3
    np.testing.assert_allclose(chi2_distance(a, b), [[1 / 3]])
    rng = np.random.default_rng(0)
    h = rng.random((12, 20))
    h /= h.sum(1, keepdims=True)
    d = chi2_distance(h, h)
    np.testing.assert_allclose(np.diag(d), 0.0, atol=1e-12)
    np.testing.assert_allclose(d, d.T)
    assert (d >= 0).all()
    A = channel_means([h, h[:, ::-1]])
    np.testing.assert_allclose(A[0], d[~np.eye(12, dtype=bool)].mean())
    K = multichannel_kernel([h, h[:, ::-1]], [h, h[:, ::-1]], A)
    np.testing.assert_allclose(np.diag(K), 1.0)
    assert ((K > 0) & (K <= 1)).all()
    assert np.linalg.eigvalsh(K).min() > -1e-9                           # the exp-chi2 kernel is PSD
    np.testing.assert_allclose(K, np.exp(-2 * d / A[0]))                 # the two channels are the same distances


def test_one_vs_all_svm_separates_toy_classes():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(c, 0.3, (10, 2)) for c in ((0, 0), (3, 0), (0, 3))])
    y = ["a"] * 10 + ["b"] * 10 + ["c"] * 10
    svm = OneVsAllSVM(C=10.0).fit(linear_kernel(x, x), y)
    assert svm.predict(linear_kernel(x, x)) == y
    assert svm.predict(linear_kernel(np.array([[3.2, 0.1]]), x)) == ["b"]
    with pytest.raises(MethodError, match="two classes"):
        OneVsAllSVM().fit(linear_kernel(x[:3], x[:3]), ["a"] * 3)


# ------------------------------------------------------------------------------------------------ encodings


def test_encoding_dimensions():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 6))
    c = kmeans(x, 5, seed=0)
    h = bovw(x, c)
    assert h.shape == (5,) and np.isclose(h.sum(), 1.0)
    assert vlad(x, c).shape == (5 * 6,)
    gmm = fit_gmm(x, 4, seed=0)
    fv = fisher_vector(x, gmm)
    assert fv.shape == (2 * 4 * 6,) and np.isclose(np.linalg.norm(fv), 1.0)
    assert not fisher_vector(x[:0], gmm).any() and not vlad(x[:0], c).any() and not bovw(x[:0], c).any()
    np.testing.assert_array_equal(kmeans(x, 5, seed=0), c)             # seeded


def test_kmeans_finds_separated_clusters():
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.normal(m, 0.1, (50, 2)) for m in ((0, 0), (5, 5), (-5, 5))])
    c = kmeans(x, 3, seed=0)
    assert sorted(map(tuple, np.round(c).astype(int).tolist())) == [(-5, 5), (0, 0), (5, 5)]


# ------------------------------------------------------------------------------------------------- config


def test_config_errors_and_full():
    with pytest.raises(ConfigError, match="encoding"):
        DenseTrajConfig(encoding="sift")
    with pytest.raises(ConfigError, match="descriptors"):
        DenseTrajConfig(descriptors=("hog", "hog"))
    with pytest.raises(ConfigError, match="bbox_mode"):
        DenseTrajConfig(bbox_mode="mask")
    with pytest.raises(ConfigError, match="k_bovw"):
        DenseTrajConfig(k_bovw=0)
    full = DenseTrajConfig.full()
    assert (full.k_bovw, full.k_gmm, full.scales, full.stride, full.length) == (4000, 256, 8, 5, 15)
    assert DTFisher().config.encoding == "fisher" and DTVLAD().config.encoding == "vlad"
    with pytest.raises(ConfigError, match="task"):
        DTBoVW().fit([], "fusion")


# ------------------------------------------------------------------------------------- simulated gestures

CLASSES = ("Help", "WantStandUp")


@pytest.fixture(scope="module")
def gestures(tmp_path_factory):
    """A tiny simulated gestures set in the real on-disk format, read back by the gestures adapter."""
    from bench.sim.registered import GesturesSim
    from bench.sim.synth import synth

    root = synth("gestures", tmp_path_factory.mktemp("g") / "gestures", subjects=3, reps=2, seed=0, classes=CLASSES)
    return GesturesSim(root).episodes()      # the simulated set's adapter carries the simulator's camera


def test_subject_box_from_the_simulator_camera(gestures):
    ep = gestures[0]
    boxes, src = subject_boxes(ep)
    assert boxes.shape == (ep.num_frames, 4) and src == "joints3d+camera"
    x, y, w, h = np.nanmedian(boxes, axis=0)
    assert 0 <= x and x + w <= 340 and 0 <= y and 40 < h < 260      # a person-sized box in the 320x240 image
    pts = np.array([[[x + w / 2, y + h / 2]] * 3, [[1.0, 1.0]] * 3])
    np.testing.assert_array_equal(inside_box(pts, np.array([0, 0]), boxes), [True, False])


def _loso_accuracy(episodes, cfg, seed=0):
    hits = 0
    for s in sorted({e.subject for e in episodes}):
        train = [e for e in episodes if e.subject != s]
        test = [e for e in episodes if e.subject == s]
        m = DTBoVW(cfg, seed=seed)
        m.fit(train, "action")
        hits += sum(p.label == e.labels["action"] for p, e in zip(m.predict(test), test))
    return hits / len(episodes)


def test_fit_predict_determinism_and_checkpoint_reuse(gestures, bench_cache):
    cfg = DenseTrajConfig()
    a = DTBoVW(cfg, seed=0)
    a.fit(gestures[2:], "action")
    pa = a.predict(gestures[:2])
    assert len(pa) == 2 and all(p.label in CLASSES and p.class_scores.shape == (2,) for p in pa)
    b = DTBoVW(cfg, seed=0)
    b.fit(gestures[2:], "action")
    assert b.loaded_from_cache
    c = DTBoVW(cfg, seed=0)
    c.use_cache = False                       # refit from scratch: the same numbers
    c.fit(gestures[2:], "action")
    for x, y, z in zip(pa, b.predict(gestures[:2]), c.predict(gestures[:2])):
        assert x.label == y.label == z.label
        np.testing.assert_allclose(x.class_scores, y.class_scores, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(x.class_scores, z.class_scores)
    step = a.latency_step(gestures[0])
    for _ in range(3):
        step()


@pytest.mark.parametrize("encoding", ["vlad", "fisher"])
def test_linear_svms_are_kept_as_weights_and_the_dual_layout_still_loads(gestures, bench_cache, tmp_path, encoding):
    """A linear SVM's checkpoint holds its weights (C rows), not the training videos' vectors (N rows): the same
    decisions as the dual ``(x X^T + 1) coef^T`` within rounding; a checkpoint in the earlier dual layout (coef
    and the training vectors) loads into the same weights."""
    from bench.core.cache import npz_bytes
    from bench.methods.dense_traj.svm import OneVsAllSVM, linear_kernel

    cfg = DenseTrajConfig(encoding=encoding, bbox_filter=True)
    m = DTBoVW(cfg, seed=0)
    m.use_cache = False
    train, test = gestures[2:], gestures[:2]
    m.fit(train, "action")
    videos = [m._video(e) for e in train]
    x_train = m._encode(videos)                                  # the encoders the fit learned
    dual = OneVsAllSVM(C=cfg.svm_c, seed=0).fit(linear_kernel(np.concatenate(x_train, 1), np.concatenate(x_train, 1)),
                                                [e.labels["action"] for e in train])
    x_test = np.concatenate(m._encode([m._video(e) for e in test]), axis=1)
    want = dual.decision(linear_kernel(x_test, np.concatenate(x_train, 1)))
    got = np.stack([p.class_scores for p in m.predict(test)])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    with np.load(io.BytesIO(m.checkpoint_bytes())) as z:
        assert z["weights"].shape == (len(m.classes), x_test.shape[1]) and not any(k.startswith("train_") for k in z.files)
        arrays = {k: z[k] for k in z.files if k not in ("weights", "bias")}
    meta = json.loads(bytes(arrays["meta"]).decode())
    meta["channels"] = len(x_train)
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    old = tmp_path / "dual.npz"                                 # the earlier layout: coef and training vectors
    old.write_bytes(npz_bytes(**arrays, coef=dual.coef, means=np.zeros(0),
                              **{f"train_{i}": x for i, x in enumerate(x_train)}))
    n = DTBoVW(cfg, seed=0)
    n.load(old)
    np.testing.assert_allclose(np.stack([p.class_scores for p in n.predict(test)]), want, rtol=1e-12, atol=1e-12)
    assert [p.label for p in n.predict(test)] == [p.label for p in m.predict(test)]


@pytest.mark.parametrize("encoding, bbox", [("bovw", False), ("bovw", True), ("vlad", False), ("vlad", True),
                                            ("fisher", True)])
def test_learnability_on_two_simulated_gestures(gestures, bench_cache, encoding, bbox, record_property):
    """Leave-one-subject-out on 3 subjects x 2 takes of two gestures: beats chance (0.5) and the majority class."""
    acc = _loso_accuracy(gestures, DenseTrajConfig(encoding=encoding, bbox_filter=bbox))
    record_property("loso_accuracy", acc)
    print(f"dense-traj {encoding} bbox={bbox}: LOSO accuracy {acc:.3f} (chance 0.5)")
    assert acc > 0.5


def test_fisher_vectors_without_the_box_filter_stay_at_chance_here(gestures, bench_cache):
    """A finding, as measured: on this 3-subject x 2-take set Fisher vectors without the box filter do not beat
    chance (0.50 LOSO), while with it (and every other encoding) they do (the test above)."""
    acc = _loso_accuracy(gestures, DenseTrajConfig(encoding="fisher", bbox_filter=False))
    print(f"dense-traj fisher bbox=False: LOSO accuracy {acc:.3f} (chance 0.5)")
    assert acc <= 0.5


def test_online_mode_detects_and_classifies(gestures, bench_cache):
    from bench.methods.dense_traj.online import measure_online_fps

    m = DTBoVW(replace(DenseTrajConfig(), bbox_filter=False))
    m.fit(gestures[2:], "action")
    frames = list(gestures[0].frames())
    res = measure_online_fps(m, frames)
    assert res["size"] == [320, 240] and res["fps"] > 0
    assert all(lab in CLASSES for _, _, lab in res["detections"])
