"""PA-MPJPE, N-MPJPE, MPJVE and per-category means: toy cases by hand and agreement with VideoPose3D."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from bench.core.errors import MetricError
from bench.metrics.pose3d import (MPJPE, MPJVE, N_MPJPE, PA_MPJPE, mpjpe, mpjve, n_mpjpe, pa_mpjpe,
                                  per_category_means, per_joint_errors, procrustes_align, scale_align,
                                  similarity_transform)

# ---- Reference: facebookresearch/VideoPose3D common/loss.py, copied literally (only comments trimmed). ----------


def vp3d_mpjpe(predicted, target):
    assert predicted.shape == target.shape
    return torch.mean(torch.norm(predicted - target, dim=len(target.shape)-1))


def vp3d_p_mpjpe(predicted, target):
    assert predicted.shape == target.shape

    muX = np.mean(target, axis=1, keepdims=True)
    muY = np.mean(predicted, axis=1, keepdims=True)

    X0 = target - muX
    Y0 = predicted - muY

    normX = np.sqrt(np.sum(X0**2, axis=(1, 2), keepdims=True))
    normY = np.sqrt(np.sum(Y0**2, axis=(1, 2), keepdims=True))

    X0 /= normX
    Y0 /= normY

    H = np.matmul(X0.transpose(0, 2, 1), Y0)
    U, s, Vt = np.linalg.svd(H)
    V = Vt.transpose(0, 2, 1)
    R = np.matmul(V, U.transpose(0, 2, 1))

    # Avoid improper rotations (reflections), i.e. rotations with det(R) = -1
    sign_detR = np.sign(np.expand_dims(np.linalg.det(R), axis=1))
    V[:, :, -1] *= sign_detR
    s[:, -1] *= sign_detR.flatten()
    R = np.matmul(V, U.transpose(0, 2, 1)) # Rotation

    tr = np.expand_dims(np.sum(s, axis=1, keepdims=True), axis=2)

    a = tr * normX / normY # Scale
    t = muX - a*np.matmul(muY, R) # Translation

    # Perform rigid transformation on the input
    predicted_aligned = a*np.matmul(predicted, R) + t

    # Return MPJPE
    return np.mean(np.linalg.norm(predicted_aligned - target, axis=len(target.shape)-1))


def vp3d_n_mpjpe(predicted, target):
    assert predicted.shape == target.shape

    norm_predicted = torch.mean(torch.sum(predicted**2, dim=3, keepdim=True), dim=2, keepdim=True)
    norm_target = torch.mean(torch.sum(target*predicted, dim=3, keepdim=True), dim=2, keepdim=True)
    scale = norm_target / norm_predicted
    return vp3d_mpjpe(scale * predicted, target)


def vp3d_mean_velocity_error(predicted, target):
    assert predicted.shape == target.shape

    velocity_predicted = np.diff(predicted, axis=0)
    velocity_target = np.diff(target, axis=0)

    return np.mean(np.linalg.norm(velocity_predicted - velocity_target, axis=len(target.shape)-1))

# ------------------------------------------------------------------------------------------------------------------


def _rot(axis: np.ndarray, deg: float) -> np.ndarray:
    """Rodrigues rotation matrix (column convention), transposed below for row vectors."""
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    th = np.radians(deg)
    return np.eye(3) + np.sin(th) * kx + (1 - np.cos(th)) * kx @ kx


# an asymmetric 5-joint "pose": no mirror plane, so a reflection cannot be undone by a rotation
POSE = np.array([[[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.7], [0.2, 0.1, -0.4]]])


def test_similarity_copy_has_zero_pa_but_positive_mpjpe():
    r = _rot(np.array([1.0, 2.0, 3.0]), 37.0)
    pred = 1.7 * POSE @ r.T + np.array([0.5, -1.0, 2.0])
    assert pa_mpjpe(pred, POSE) == pytest.approx(0.0, abs=1e-12)
    assert mpjpe(pred, POSE) > 0.5
    a, rr, t = similarity_transform(pred, POSE)
    assert a[0] == pytest.approx(1 / 1.7)
    assert np.linalg.det(rr[0]) == pytest.approx(1.0)
    np.testing.assert_allclose(procrustes_align(pred, POSE), POSE, atol=1e-12)


def test_reflection_is_not_aligned():
    mirrored = POSE * np.array([-1.0, 1.0, 1.0])
    err = pa_mpjpe(mirrored, POSE)
    assert err > 0.01
    assert err == pytest.approx(vp3d_p_mpjpe(mirrored.copy(), POSE.copy()))
    _, r, _ = similarity_transform(mirrored, POSE)
    assert np.linalg.det(r[0]) == pytest.approx(1.0)
    # without the sign fix the best orthogonal map *is* the mirror and the error would vanish
    x0 = POSE[0] - POSE[0].mean(0)
    y0 = mirrored[0] - mirrored[0].mean(0)
    u, _, vt = np.linalg.svd(x0.T @ y0)
    improper = vt.T @ u.T
    assert np.linalg.det(improper) == pytest.approx(-1.0)
    np.testing.assert_allclose(y0 @ improper, x0, atol=1e-12)


def test_pa_mpjpe_hand_case_translation_only():
    # a pure translation is removed entirely; a pure scale too
    assert pa_mpjpe(POSE + 3.0, POSE) == pytest.approx(0.0, abs=1e-12)
    assert pa_mpjpe(0.25 * POSE, POSE) == pytest.approx(0.0, abs=1e-12)


def test_collapsed_prediction_maps_to_target_centroid():
    pred = np.zeros_like(POSE)
    expected = np.linalg.norm(POSE[0] - POSE[0].mean(0), axis=-1).mean()
    assert pa_mpjpe(pred, POSE) == pytest.approx(expected)
    assert n_mpjpe(pred, POSE) == pytest.approx(np.linalg.norm(POSE[0], axis=-1).mean())


def test_agrees_with_videopose3d_on_random_poses():
    rng = np.random.default_rng(0)
    target = rng.normal(size=(64, 17, 3))
    pred = target @ _rot(rng.normal(size=3), 50.0).T * 0.8 + rng.normal(scale=0.1, size=target.shape)
    pred[::3] *= np.array([1.0, -1.0, 1.0])  # a third mirrored: the reflection branch is taken
    assert pa_mpjpe(pred, target) == pytest.approx(vp3d_p_mpjpe(pred.copy(), target.copy()), rel=1e-10)
    tp = torch.from_numpy(pred)[None]
    tt = torch.from_numpy(target)[None]
    assert n_mpjpe(pred, target) == pytest.approx(float(vp3d_n_mpjpe(tp, tt)), rel=1e-10)
    assert mpjpe(pred, target) == pytest.approx(float(vp3d_mpjpe(tp, tt)), rel=1e-10)
    assert mpjve(pred, target) == pytest.approx(vp3d_mean_velocity_error(pred, target), rel=1e-12)


def test_n_mpjpe_scale_by_hand():
    # pred = 2 x target: s = <p,t>/<p,p> = 1/2, exactly undone
    assert n_mpjpe(2.0 * POSE, POSE) == pytest.approx(0.0, abs=1e-15)
    # one joint (1, 0, 0) predicted at (2, 1, 0): s = 2 / 5; aligned (0.8, 0.4, 0); error sqrt(0.04 + 0.16)
    assert n_mpjpe(np.array([[[2.0, 1.0, 0.0]]]), np.array([[[1.0, 0.0, 0.0]]])) == pytest.approx(np.sqrt(0.2))
    np.testing.assert_allclose(scale_align(np.array([[[2.0, 1.0, 0.0]]]), np.array([[[1.0, 0.0, 0.0]]])),
                               [[[0.8, 0.4, 0.0]]])


def test_mpjve_by_hand_and_fps():
    t = np.zeros((4, 2, 3))
    p = t.copy()
    p[2, 0, 2] = 0.03  # joint 0 bumps 3 cm at frame 2: velocity errors 0.03 (1->2) and 0.03 (2->3)
    # 3 frame steps x 2 joints = 6 velocity errors, two of 0.03
    assert mpjve(p, t) == pytest.approx(2 * 0.03 / 6)
    assert mpjve(p, t, fps=30.0) == pytest.approx(30.0 * 2 * 0.03 / 6)


def test_per_category_means_by_hand():
    err = np.array([[1.0, 3.0], [2.0, 2.0], [10.0, 20.0]])
    out = per_category_means(err, ["sport", "dance", "sport"])
    assert out == {"dance": 2.0, "sport": pytest.approx((1 + 3 + 10 + 20) / 4)}
    assert list(out) == ["dance", "sport"]


def test_existing_api_unchanged():
    assert mpjpe(np.zeros((1, 2, 3)), np.array([[[0, 0, 1.0], [0, 0, 0]]])) == 0.5
    p = np.array([[[1.0, 0, 0], [1.0, 0, 1.0]]])
    t = np.array([[[0.0, 0, 0], [0.0, 0, 1.0]]])
    assert per_joint_errors(p, t, root=0).tolist() == [[0.0, 0.0]]
    assert MPJPE.name == "mpjpe" and MPJPE.fn is mpjpe


def test_registry_entries():
    assert (PA_MPJPE.name, PA_MPJPE.direction, PA_MPJPE.unit) == ("pa_mpjpe", "lower", "m")
    assert N_MPJPE.fn is n_mpjpe and MPJVE.fn is mpjve


@pytest.mark.parametrize("fn", [pa_mpjpe, n_mpjpe, mpjve])
def test_bad_inputs(fn):
    good = np.zeros((3, 4, 3))
    nan = good.copy()
    nan[1, 2, 0] = np.nan
    with pytest.raises(MetricError, match="non-finite values at 1 .* frame 1, joint 2"):
        fn(nan, good)
    with pytest.raises(MetricError, match="targets contain 1 non-finite"):
        fn(good, np.where(np.isnan(nan), np.inf, good))
    with pytest.raises(MetricError, match="same shape"):
        fn(good, np.zeros((3, 5, 3)))
    with pytest.raises(MetricError, match=r"\(N, J, 3\)"):
        fn(np.zeros((3, 4, 2)), np.zeros((3, 4, 2)))


def test_bad_inputs_specific():
    with pytest.raises(MetricError, match="at least 2 frames"):
        mpjve(np.zeros((1, 4, 3)), np.zeros((1, 4, 3)))
    with pytest.raises(MetricError, match="fps"):
        mpjve(np.zeros((2, 4, 3)), np.zeros((2, 4, 3)), fps=-1.0)
    with pytest.raises(MetricError, match="one key per sample"):
        per_category_means(np.zeros(3), ["a", "b"])
    with pytest.raises(MetricError, match="non-finite"):
        per_category_means(np.array([1.0, np.nan]), ["a", "b"])
