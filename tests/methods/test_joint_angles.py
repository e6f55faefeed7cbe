"""The joint-angle methods of paper 002: raw angles, sparse-coding denoising (section 3.6), Kalman smoothing."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bench.methods.joint_angles import (
    AnglesEKF,
    AnglesEKFConfig,
    AnglesRaw,
    AnglesSparse,
    AnglesSparseConfig,
)
from bench.methods.joint_angles.ekf import kalman_smooth
from bench.methods.joint_angles.sparse import learn_dictionary, objective, sparse_code
from bench.core.errors import ConfigError, MethodError
from bench.metrics.angles import threshold_curves
from bench.geometry.skeletons import LAYOUTS
from bench.core.types import Episode

# Toy-sized: a quarter of the paper's K and a few solver steps, so that every fit takes about a second.
SMALL = AnglesSparseConfig(n_atoms=48, dict_iters=3, code_iters=30)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def fold():
    """One leave-one-subject-out fold of the simulated elderly-gesture set, as the joint-angles task prepares it."""
    from bench.sim.simulate import simulate_episodes
    from bench.tasks.joint_angles import JointAnglesTask

    task = JointAnglesTask()
    eps = simulate_episodes("gestures", subjects=3, reps=1, seed=0)
    train = task.prepare([e for e in eps if e.subject != "s01"], 0)
    test = task.prepare([e for e in eps if e.subject == "s01"], 0)
    return train, test


def _rmse(preds, test) -> float:
    p = np.concatenate([x.angles for x in preds])
    c = np.concatenate([x.angle_confidence for x in preds])
    t = np.concatenate([e.angles for e in test])
    c = np.where(np.isfinite(p), c, -np.inf)
    rmse, _ = threshold_curves(p, t, c, np.array([0.2]))
    return float(rmse.mean())


# -- sparse coding: solver against closed forms ------------------------------------------------------------

def test_sparse_code_matches_the_closed_form_on_an_orthonormal_dictionary():
    # With D orthonormal, eq. 4 separates: w = soft(Dᵀx, λ1/2) / (1 + λ2).
    rng = np.random.default_rng(0)
    D, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    X = rng.normal(scale=20.0, size=(6, 5))
    l1, l2 = 10.0, 0.5
    c = D.T @ X
    expected = np.sign(c) * np.maximum(np.abs(c) - l1 / 2, 0) / (1 + l2)
    W = sparse_code(X, D, l1, l2, iters=500)
    np.testing.assert_allclose(W, expected, atol=1e-6)


def test_masked_sparse_code_ignores_missing_entries():
    rng = np.random.default_rng(1)
    D = rng.normal(size=(8, 12))
    D /= np.linalg.norm(D, axis=0)
    X = rng.normal(scale=10.0, size=(8, 3))
    mask = np.ones_like(X, dtype=bool)
    np.testing.assert_allclose(sparse_code(X, D, 1.0, 0.01, iters=200, mask=mask),
                               sparse_code(X, D, 1.0, 0.01, iters=200))
    mask[2] = False
    garbage = X.copy()
    garbage[2] = 1e6                      # whatever sits in a masked entry must not matter
    np.testing.assert_allclose(sparse_code(garbage, D, 1.0, 0.01, iters=200, mask=mask),
                               sparse_code(X, D, 1.0, 0.01, iters=200, mask=mask))


def test_dictionary_learning_lowers_eq3_and_keeps_atoms_in_the_unit_ball():
    rng = np.random.default_rng(2)
    truth = rng.normal(size=(10, 15))
    truth /= np.linalg.norm(truth, axis=0)
    codes = np.where(rng.random((15, 300)) < 0.15, rng.normal(scale=30.0, size=(15, 300)), 0.0)
    X = truth @ codes + rng.normal(scale=0.5, size=(10, 300))
    D, history = learn_dictionary(X, 15, 1.0, 0.001, iters=8, code_iters=60, rng=np.random.default_rng(0))
    assert history[-1] < history[0]
    assert all(b <= a * (1 + 1e-3) for a, b in itertools.pairwise(history))      # (nearly) monotone
    assert np.linalg.norm(D, axis=0).max() <= 1 + 1e-9
    W = sparse_code(X, D, 1.0, 0.001, iters=60)
    assert objective(X, D, W, 1.0, 0.001) == pytest.approx(history[-1], rel=0.05)


# -- angles-raw -------------------------------------------------------------------------------------------

def _toy_episode(conf: np.ndarray | None = None) -> Episode:
    skel = LAYOUTS["coco17"]
    rng = np.random.default_rng(3)
    j = rng.normal(size=(5, skel.num_joints, 3))
    return Episode(id="toy", dataset="toy", subject="s", fps=10.0, skeleton=skel, joints3d=j, confidence=conf)


def test_raw_confidence_is_the_smallest_of_the_three_joints():
    from bench.geometry.angles import hip_knee_specs, joint_angles

    conf = np.ones((5, 17))
    conf[1, 5] = 0.3                      # left shoulder: left hip angle only
    conf[2, 13] = 0.5                     # left knee: left hip and left knee angles
    ep = _toy_episode(conf)
    j = ep.joints3d.copy()
    j[3, 16] = np.nan                     # right ankle lost: right knee angle
    ep = Episode(**{**{f: getattr(ep, f) for f in ("id", "dataset", "subject", "fps", "skeleton")},
                    "joints3d": j, "confidence": conf})
    (pred,) = AnglesRaw().predict([ep])
    assert pred.angles.shape == (5, 4) and pred.angle_confidence.shape == (5, 4)
    np.testing.assert_allclose(pred.angles, joint_angles(j, hip_knee_specs(ep.skeleton)))
    assert pred.angle_confidence[1].tolist() == [0.3, 1, 1, 1]
    assert pred.angle_confidence[2].tolist() == [0.5, 1, 0.5, 1]
    assert pred.angle_confidence[3].tolist() == [1, 1, 1, 0]        # NaN angle: confidence 0
    assert np.isnan(pred.angles[3, 3])


def test_raw_without_confidences_claims_every_finite_angle():
    (pred,) = AnglesRaw().predict([_toy_episode(None)])
    assert (pred.angle_confidence == 1).all()
    with pytest.raises(MethodError, match="no joints3d"):
        AnglesRaw().predict([Episode(id="x", dataset="toy", subject="", fps=10.0, skeleton=LAYOUTS["coco17"])])


# -- angles-sparse ----------------------------------------------------------------------------------------

def test_sparse_config_errors():
    with pytest.raises(ConfigError, match="n_atoms must be an integer >= 1"):
        AnglesSparseConfig(n_atoms=0)
    with pytest.raises(ConfigError, match="lambda1 must be a number >= 0"):
        AnglesSparseConfig(lambda1=-1.0)
    with pytest.raises(ConfigError, match="window_s must be > 0"):
        AnglesSparseConfig(window_s=0.0)
    with pytest.raises(ConfigError, match="min_confidence must be in"):
        AnglesSparseConfig(min_confidence=2.0)
    paper = AnglesSparseConfig()
    assert (paper.n_atoms, paper.lambda1, paper.lambda2) == (200, 10.0, 0.001)       # section 3.7
    assert AnglesSparseConfig.full().n_atoms == 200


def test_sparse_needs_ground_truth_and_a_fit(fold):
    train, test = fold
    with pytest.raises(MethodError, match="fitted"):
        AnglesSparse(SMALL).predict(test[:1])
    from dataclasses import replace

    with pytest.raises(MethodError, match="ground-truth angles"):
        AnglesSparse(SMALL).fit([replace(e, angles=None) for e in train[:2]], "joint-angles")


def test_sparse_trains_deterministically_and_reuses_its_checkpoint(fold, tmp_path, monkeypatch):
    train, test = fold[0][:6], fold[1][:3]
    a = AnglesSparse(SMALL, seed=0)
    a.fit(train, "joint-angles")
    assert not a.from_cache and a.loss_history[-1] < a.loss_history[0]        # eq. 3 goes down
    assert a.dictionary.shape == (a.window * 4, SMALL.n_atoms)
    pa = a.predict(test)
    assert [p.episode_id for p in pa] == [e.id for e in test]
    assert all(p.angles.shape == e.angles.shape == p.angle_confidence.shape for p, e in zip(pa, test))

    b = AnglesSparse(SMALL, seed=0)                   # same cache: loads
    b.fit(train, "joint-angles")
    assert b.from_cache
    for p, q in zip(pa, b.predict(test)):
        np.testing.assert_array_equal(p.angles, q.angles)

    monkeypatch.setenv("BENCH_CACHE", str(tmp_path / "other"))
    c = AnglesSparse(SMALL, seed=0)                   # fresh cache: trains again, same result
    c.fit(train, "joint-angles")
    assert not c.from_cache
    for p, q in zip(pa, c.predict(test)):
        np.testing.assert_array_equal(p.angles, q.angles)

    c.save(tmp_path / "ckpt.npz")
    d = AnglesSparse(seed=0)
    d.load(tmp_path / "ckpt.npz")
    assert d.config == SMALL
    np.testing.assert_array_equal(d.predict(test[:1])[0].angles, pa[0].angles)
    assert np.isfinite(a.latency_step(test[0])()).all()


def test_denoised_and_smoothed_angles_beat_raw_angles(fold):
    """Learnability on simulated Kinect data (gestures, 3 subjects; train s02+s03, test s01), at eps 0.2.

    Measured when written: raw 7.86 deg, sparse (toy config) ~2.9 deg, EKF 2.39 deg.
    """
    train, test = fold
    raw = _rmse(AnglesRaw().predict(test), test)
    sparse = AnglesSparse(SMALL)
    sparse.fit(train, "joint-angles")
    den = _rmse(sparse.predict(test), test)
    ekf = AnglesEKF()
    ekf.fit(train, "joint-angles")
    smooth = _rmse(ekf.predict(test), test)
    print(f"angle RMSE at eps 0.2: raw {raw:.2f}, sparse {den:.2f}, ekf {smooth:.2f} deg")
    assert den < raw
    assert smooth < raw


# -- angles-ekf -------------------------------------------------------------------------------------------

def test_kalman_smoother_reduces_noise_on_a_constant_angle():
    rng = np.random.default_rng(4)
    truth = np.full((200, 2), 90.0)
    z = truth + rng.normal(scale=5.0, size=truth.shape)
    z[50:60, 1] = np.nan                                          # a dropout is bridged
    std = np.where(np.isfinite(z), 5.0, np.inf)
    filt = kalman_smooth(z, std, 0.1, 1.0, init_std=30.0, init_vel_std=10.0, smoother=False)
    smooth = kalman_smooth(z, std, 0.1, 1.0, init_std=30.0, init_vel_std=10.0)
    err = lambda x: np.sqrt(np.nanmean((x - truth)[20:] ** 2))
    assert np.isfinite(smooth).all()
    assert err(smooth) < err(filt) < err(z)
    never = kalman_smooth(np.full((5, 1), np.nan), np.full((5, 1), np.inf), 0.1, 1.0, init_std=1.0, init_vel_std=1.0)
    assert np.isnan(never).all()


def test_ekf_fits_its_noise_and_round_trips(fold, tmp_path):
    train, test = fold
    m = AnglesEKF()
    m.fit(train, "joint-angles")
    assert 0.5 < m.meas_std < 30 and m.accel_psd > 0
    m.save(tmp_path / "ekf.json")
    n = AnglesEKF()
    n.load(tmp_path / "ekf.json")
    assert (n.meas_std, n.accel_psd) == (m.meas_std, m.accel_psd)
    np.testing.assert_array_equal(n.predict(test[:1])[0].angles, m.predict(test[:1])[0].angles)
    assert np.isfinite(m.latency_step(test[0])()).all()
    with pytest.raises(ConfigError, match="meas_std must be a positive number"):
        AnglesEKFConfig(meas_std=0.0)


# -- section 3.5: parts from beliefs and depth -------------------------------------------------------------

def test_parts_to_3d_back_projects_the_maximum_belief_and_thresholds_it():
    from bench.methods.joint_angles import parts_to_3d

    K = np.array([[100.0, 0, 16], [0, 100.0, 12], [0, 0, 1]])
    b = np.zeros((1, 3, 24, 32))
    b[0, 0, 12, 26] = 0.9                      # 10 px right of centre, depth 2 m: x = 0.2 m
    b[0, 1, 2, 16] = 0.6                       # on a depth hole: the neighbourhood median stands in
    b[0, 2, 5, 5] = 0.1                        # below epsilon: absent
    depth = np.full((1, 24, 32), 2.0)
    depth[0, :6, 10:20] = 3.0
    depth[0, 2, 16] = 0.0
    j, c = parts_to_3d(b, depth, K, epsilon=0.2)
    np.testing.assert_allclose(j[0, 0], [0.2, 0.0, 2.0])
    np.testing.assert_allclose(j[0, 1], [0.0, -0.3, 3.0])
    assert np.isnan(j[0, 2]).all() and c[0].tolist() == [0.9, 0.6, 0.0]
    with pytest.raises(MethodError, match="expected beliefs"):
        parts_to_3d(b, depth[0], K)
