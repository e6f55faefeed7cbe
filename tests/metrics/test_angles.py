"""Hip/knee angles, wrapped RMSE and the confidence-threshold detection rate (paper 002, section 3.7, Fig. 5)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.core.errors import MetricError
from bench.geometry.angles import AngleSpec, angle_confidence, hip_knee_specs, joint_angles, wrap_degrees
from bench.metrics.angles import ANGLE_DETECTION_RATE, ANGLE_RMSE, angle_rmse, detection_rate, mean_angle_rmse, mean_angle_rmse_at, mean_detection_rate, rmse_at_threshold, threshold_curves
from bench.geometry.skeletons import CAD60, COCO17, MPII16

SPEC = [AngleSpec("x", 0, 1, 2)]


def test_angles_by_hand():
    j = np.array([
        [[0.0, 1, 0], [0, 0, 0], [1, 0, 0]],     # 90
        [[0.0, 1, 0], [0, 0, 0], [0, -2, 0]],    # 180 (straight)
        [[1.0, 1, 0], [0, 0, 0], [3, 0, 0]],     # 45
        [[0.0, 0, 1], [0, 0, 0], [0, 0, 5]],     # 0 (folded)
    ])
    np.testing.assert_allclose(joint_angles(j, SPEC)[:, 0], [90.0, 180.0, 45.0, 0.0], atol=1e-12)


def test_angles_match_arccos_and_nan_for_missing_or_degenerate():
    rng = np.random.default_rng(1)
    j = rng.normal(size=(50, 3, 3))
    u, v = j[:, 0] - j[:, 1], j[:, 2] - j[:, 1]
    ref = np.degrees(np.arccos((u * v).sum(-1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)))
    np.testing.assert_allclose(joint_angles(j, SPEC)[:, 0], ref, atol=1e-9)
    j[3, 0] = np.nan       # a dropped part
    j[4, 2] = j[4, 1]      # zero-length segment
    out = joint_angles(j, SPEC)[:, 0]
    assert np.isnan(out[3]) and np.isnan(out[4]) and np.isfinite(np.delete(out, [3, 4])).all()


def test_hip_knee_specs():
    s = hip_knee_specs(MPII16)
    assert [x.name for x in s] == ["left_hip", "right_hip", "left_knee", "right_knee"]
    # MPII: l_shoulder 13, l_hip 3, l_knee 4, l_ankle 5; r_shoulder 12, r_hip 2, r_knee 1, r_ankle 0
    assert [(x.a, x.b, x.c) for x in s] == [(13, 3, 4), (12, 2, 1), (3, 4, 5), (2, 1, 0)]
    c = hip_knee_specs(COCO17)
    assert (c[3].a, c[3].b, c[3].c) == (12, 14, 16)
    assert hip_knee_specs(CAD60)[2].c == CAD60.index("LEFT_FOOT")


def test_standing_pose_angles():
    # an upright COCO body: shoulder above hip above knee above ankle -> every hip and knee angle is 180
    j = np.zeros((1, 17, 3))
    for side, x in ((0, -0.1), (1, 0.1)):
        j[0, 5 + side] = [x, 1.5, 0]
        j[0, 11 + side] = [x, 1.0, 0]
        j[0, 13 + side] = [x, 0.5, 0]
        j[0, 15 + side] = [x, 0.0, 0]
    np.testing.assert_allclose(joint_angles(j, hip_knee_specs(COCO17)), [[180.0] * 4])
    j[0, 13, 2] = 0.5  # left knee 0.5 forward: thigh (0, -.5, .5) vs trunk (0, .5, 0) -> 135; thigh vs shin -> 90
    a = joint_angles(j, hip_knee_specs(COCO17))[0]
    assert a[0] == pytest.approx(135.0) and a[2] == pytest.approx(90.0)


def test_wrap_and_rmse_by_hand():
    assert wrap_degrees(np.array([180.0, -180.0, 181.0, -181.0, 360.0, 0.0])).tolist() == \
        [180.0, 180.0, -179.0, 179.0, 0.0, 0.0]
    pred = np.array([[350.0, 30.0], [5.0, 30.0]])
    target = np.array([[10.0, 0.0], [0.0, 0.0]])
    # angle 0: errors -20 and 5 -> sqrt((400 + 25) / 2); angle 1: 30, 30 -> 30
    np.testing.assert_allclose(angle_rmse(pred, target), [np.sqrt(425 / 2), 30.0])
    assert mean_angle_rmse(pred, target) == pytest.approx((np.sqrt(425 / 2) + 30.0) / 2)


def test_detection_rate_and_rmse_at_threshold_by_hand():
    # 5 frames, 4 joints; the angle uses joints 0, 1, 2 (joint 3 never matters)
    conf = np.array([
        [0.9, 0.9, 0.9, 0.0],
        [0.9, 0.1, 0.9, 0.0],   # joint 1 weak
        [0.3, 0.9, 0.9, 0.0],
        [0.2, 0.2, 0.2, 0.0],   # exactly at 0.2: detected at eps = 0.2 (>=)
        [0.05, 0.9, 0.9, 0.0],
    ])
    ac = angle_confidence(conf, SPEC)
    np.testing.assert_allclose(ac[:, 0], [0.9, 0.1, 0.3, 0.2, 0.05])
    pred = np.array([[10.0], [np.nan], [20.0], [40.0], [np.nan]])  # NaN only where not detected at 0.2
    target = np.zeros((5, 1))
    rmse, rate = rmse_at_threshold(pred, target, ac, 0.2)
    # detected at 0.2: frames 0, 2, 3 -> rate 3/5; RMSE sqrt((100 + 400 + 1600) / 3)
    assert rate.tolist() == [pytest.approx(0.6)]
    assert rmse[0] == pytest.approx(np.sqrt(2100 / 3))
    assert detection_rate(ac, 0.2).tolist() == [pytest.approx(0.6)]
    assert mean_detection_rate(ac, 0.5) == pytest.approx(0.2)
    assert mean_angle_rmse_at(pred, target, ac, 0.25) == pytest.approx(np.sqrt(500 / 2))
    with pytest.raises(MetricError, match="non-finite in 1 scored .* frame 1"):
        rmse_at_threshold(pred, target, ac, 0.1)


def test_curves_equal_the_loop_and_are_monotone_in_rate():
    rng = np.random.default_rng(2)
    t, a = 200, 4
    target = rng.uniform(60, 180, size=(t, a))
    ac = rng.uniform(0, 1, size=(t, a))
    # errors grow as confidence drops, as in Fig. 5
    pred = target + rng.normal(size=(t, a)) * (1.0 + 30.0 * (1 - ac))
    eps = np.linspace(0.0, 0.9, 10)
    rmse, rate = threshold_curves(pred, target, ac, eps)
    assert rmse.shape == rate.shape == (10, 4)
    for i, e in enumerate(eps):
        r1, d1 = rmse_at_threshold(pred, target, ac, float(e))
        np.testing.assert_allclose(rmse[i], r1)
        np.testing.assert_allclose(rate[i], d1)
        det = ac >= e
        np.testing.assert_allclose(rmse[i], angle_rmse(pred, target, detected=det))
    assert (np.diff(rate, axis=0) <= 0).all()
    assert rmse[-1].mean() < rmse[0].mean()


def test_never_detected_is_nan():
    rmse, rate = threshold_curves(np.zeros((2, 1)), np.zeros((2, 1)), np.full((2, 1), 0.1), np.array([0.5]))
    assert np.isnan(rmse[0, 0]) and rate[0, 0] == 0.0


def test_registry_entries():
    assert (ANGLE_RMSE.name, ANGLE_RMSE.direction, ANGLE_RMSE.unit) == ("angle_rmse", "lower", "deg")
    assert ANGLE_DETECTION_RATE.direction == "higher"


def test_bad_inputs():
    with pytest.raises(MetricError, match=r"\(T, J, 3\)"):
        joint_angles(np.zeros((2, 3, 2)), SPEC)
    with pytest.raises(MetricError, match="outside 0..2"):
        joint_angles(np.zeros((2, 3, 3)), [AngleSpec("bad", 0, 1, 3)])
    with pytest.raises(MetricError, match="same shape"):
        angle_rmse(np.zeros((3, 2)), np.zeros((3, 1)))
    with pytest.raises(MetricError, match="target angles contain 1 non-finite"):
        angle_rmse(np.zeros((3, 1)), np.array([[0.0], [np.nan], [0.0]]))
    with pytest.raises(MetricError, match="non-finite in 1 scored"):
        angle_rmse(np.array([[0.0], [np.inf]]), np.zeros((2, 1)))
    with pytest.raises(MetricError, match="per-angle confidences of shape"):
        threshold_curves(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 2)), np.array([0.1]))
    with pytest.raises(MetricError, match="1-D array of thresholds"):
        threshold_curves(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((2, 2)))
    with pytest.raises(MetricError, match=r"\(T, J\)"):
        angle_confidence(np.zeros((3, 4, 1)), SPEC)
    with pytest.raises(MetricError, match="no hip/knee joint names"):
        from bench.core.types import Skeleton
        hip_knee_specs(Skeleton("toy", ("a", "b")))
