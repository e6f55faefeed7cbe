"""PCKh / PCK on the real MPII sample (5 persons from mmpose's tests) against hand-counted answers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bench.core.errors import MetricError
from bench.metrics.pck import (PCK, PCKH, bbox_size, head_size_from_boxes, head_size_from_segment, pck, pck_mean,
                               pckh, pckh_mean, torso_size)

SAMPLE = Path(__file__).resolve().parents[2] / "datasets" / "samples" / "mpii" / "test_mpii.json"


@pytest.fixture(scope="module")
def mpii() -> tuple[np.ndarray, np.ndarray]:
    people = json.loads(SAMPLE.read_text())
    gt = np.array([p["joints"] for p in people], dtype=float)        # (5, 16, 2), MATLAB 1-based pixels
    vis = np.array([p["joints_vis"] for p in people], dtype=int)     # (5, 16)
    return gt, vis


def _shifted(gt: np.ndarray) -> np.ndarray:
    """Predictions = GT + known offsets, with a 40 px head size for everybody (boundary = 20 px)."""
    pred = gt.copy()
    # person 0: exact.
    # person 1 (all visible): j0 +20 px in x and j1 (12, -16) -> exactly 20 px = 0.5 head sizes (the boundary);
    # j10 30 px (miss); j12 19 px (hit).
    pred[1, 0] += [20.0, 0.0]
    pred[1, 1] += [12.0, -16.0]
    pred[1, 10] += [30.0, 0.0]
    pred[1, 12] += [19.0, 0.0]
    # person 2 (j0, j5 not visible): those are far off but do not count; j12 NaN (miss); j3 21 px (miss).
    pred[2, 0] += [500.0, 500.0]
    pred[2, 5] = np.nan
    pred[2, 12] = np.nan
    pred[2, 3] += [0.0, 21.0]
    # person 3 (j0, j5 not visible): j14 at infinity (miss).
    pred[3, 14] = [np.inf, 0.0]
    # person 4: every joint 25 px off (all misses).
    pred[4] += [0.0, 25.0]
    return pred


HEAD = np.full(5, 40.0)


def test_sample_is_the_expected_one(mpii):
    gt, vis = mpii
    assert gt.shape == (5, 16, 2)
    assert vis[:, 0].tolist() == [1, 1, 0, 0, 1] and vis[:, 5].tolist() == [1, 1, 0, 0, 1]
    assert vis.sum() == 76
    # the boundary shifts sit on integer coordinates, so the 20 px distances are exact
    assert gt[1, 0].tolist() == [317.0, 412.0] and gt[1, 1].tolist() == [318.0, 299.0]


def test_pckh_mmpose_strict_by_hand(mpii):
    gt, vis = mpii
    r = pckh(_shifted(gt), gt, vis, HEAD)
    # visible counts: j0 and j5 in persons 0, 1, 4 -> 3; every other joint 5.
    assert r.counts.tolist() == [3, 5, 5, 5, 5, 3] + [5] * 10
    # misses under "<": person 4 everywhere; plus j0, j1 (boundary, p1), j3 (p2), j10 (p1), j12 (p2 NaN), j14 (p3 inf)
    expected = {0: 1 / 3, 1: 3 / 5, 3: 3 / 5, 5: 2 / 3, 10: 3 / 5, 12: 3 / 5, 14: 3 / 5}
    for j in range(16):
        assert r.per_joint[j] == pytest.approx(100.0 * expected.get(j, 4 / 5)), j
    # mean over the 14 joints other than pelvis/thorax, weighted by counts: 46 correct of 66 visible
    # (j0 1 + j5 2 + five joints x 3 + seven joints {2,4,8,9,11,13,15} x 4 = 46; 3 + 3 + 12 x 5 = 66)
    assert r.mean == pytest.approx(100.0 * 46 / 66)
    assert r.groups == pytest.approx({"Head": 80.0, "Shoulder": 70.0, "Elbow": 70.0, "Wrist": 70.0, "Hip": 70.0,
                                      "Knee": 70.0, "Ankle": 50.0})
    assert pckh_mean(_shifted(gt), gt, vis, HEAD) == pytest.approx(100.0 * 46 / 66)


def test_pckh_hrnet_boundary_counts_as_correct(mpii):
    gt, vis = mpii
    r = pckh(_shifted(gt), gt, vis, HEAD, convention="hrnet")
    # "<=": the two boundary joints of person 1 become correct: j0 2/3, j1 4/5, and 48 of 66 overall
    assert r.per_joint[0] == pytest.approx(100.0 * 2 / 3)
    assert r.per_joint[1] == pytest.approx(100.0 * 4 / 5)
    assert r.mean == pytest.approx(100.0 * 48 / 66)
    assert r.groups["Ankle"] == pytest.approx(50.0 * (2 / 3 + 2 / 3))
    assert r.groups["Knee"] == pytest.approx(80.0)


def test_upper_neck_is_in_the_mean_pelvis_and_thorax_are_not(mpii):
    gt, vis = mpii
    pred = gt.copy()
    pred[:, 6] += 100.0  # pelvis and thorax wrong: no effect on the mean
    pred[:, 7] += 100.0
    assert pckh(pred, gt, vis, HEAD).mean == pytest.approx(100.0)
    pred = gt.copy()
    pred[:, 8] += 100.0  # upper neck wrong: 5 of 66 visible scored joints lost
    assert pckh(pred, gt, vis, HEAD).mean == pytest.approx(100.0 * 61 / 66)


def test_pred_offset_for_zero_based_predictions(mpii):
    gt, vis = mpii
    zero_based = _shifted(gt) - 1.0
    r = pckh(zero_based, gt, vis, HEAD, pred_offset=1.0)
    assert r.mean == pytest.approx(100.0 * 46 / 66)
    # without the +1 the offsets move by (-1, -1): person 1's j0 (20, 0) becomes (19, -1), |.| = 19.03 < 20, a hit;
    # j1 (12, -16) becomes (11, -17), |.| = sqrt(410) = 20.25, still a miss -> 47 of 66
    assert pckh(zero_based, gt, vis, HEAD).mean == pytest.approx(100.0 * 47 / 66)


def test_head_size_from_segment_on_the_sample(mpii):
    gt, vis = mpii
    h = head_size_from_segment(gt, vis)          # the calibrated substitute: 0.75 x the segment
    # person 0: upper neck (982.7591, 235.9694), head top (962.2409, 80.0306)
    assert h[0] == pytest.approx(0.75 * math.hypot(982.7591 - 962.2409, 235.9694 - 80.0306))
    # person 1: upper neck (329.9945, 162.1051), head top (347.0055, 105.8949)
    assert h[1] == pytest.approx(0.75 * math.hypot(347.0055 - 329.9945, 162.1051 - 105.8949))
    assert head_size_from_segment(gt, vis, factor=0.5)[0] == pytest.approx(h[0] / 0.75 / 2)
    # a shift of 0.49 head sizes is correct everywhere, 0.51 nowhere
    unit = np.array([0.6, 0.8])  # unit vector
    assert pckh(gt + 0.49 * h[:, None, None] * unit, gt, vis, h).mean == pytest.approx(100.0)
    assert pckh(gt + 0.51 * h[:, None, None] * unit, gt, vis, h).mean == 0.0
    hidden = vis.copy()
    hidden[2, 9] = 0
    assert np.isnan(head_size_from_segment(gt, hidden)[2])


def test_head_size_from_boxes():
    assert head_size_from_boxes(np.array([[10.0, 10.0, 40.0, 50.0]])).tolist() == pytest.approx([0.6 * 50.0])


def test_invisible_joints_do_not_count_even_when_nan(mpii):
    gt, vis = mpii
    gt2 = gt.copy()
    gt2[2, 0] = np.nan  # not visible: allowed
    r = pckh(gt2.copy(), gt2, vis, HEAD)
    assert r.mean == 100.0 and r.counts[0] == 3


def test_joint_without_any_visible_instance_is_nan_and_not_in_mean():
    t = np.zeros((2, 16, 2))
    vis = np.ones((2, 16))
    vis[:, 0] = 0
    r = pckh(t, t, vis, np.array([10.0, 10.0]))
    assert np.isnan(r.per_joint[0]) and r.mean == 100.0 and np.isnan(r.groups["Ankle"])


def test_pck_bbox_uniform_mean():
    # 3 persons, 2 joints; boxes max side 100 -> 5 px at thr 0.05 is the boundary (strict: a miss)
    t = np.zeros((3, 2, 2))
    p = t.copy()
    p[0, 0] = [5.0, 0.0]      # boundary -> miss under "<"
    p[1, 0] = [4.0, 0.0]      # hit
    p[2, 1] = [np.nan, 0.0]   # NaN -> miss
    vis = np.array([[1, 1], [1, 1], [0, 1]])
    norm = bbox_size(np.array([[0, 0, 100.0, 50.0], [0, 0, 20.0, 100.0], [5, 5, 100.0, 100.0]]))
    assert norm.tolist() == [100.0, 100.0, 100.0]
    r = pck(p, t, vis, norm)
    # joint 0: 1 of 2 visible correct; joint 1: 2 of 3; uniform mean (1/2 + 2/3) / 2
    assert r.per_joint.tolist() == pytest.approx([0.5, 2 / 3])
    assert r.mean == pytest.approx((0.5 + 2 / 3) / 2)
    assert pck(p, t, vis, norm, convention="hrnet").per_joint[0] == 1.0
    assert pck_mean(p, t, vis, norm) == r.mean


def test_pck_torso_on_the_sample(mpii):
    gt, vis = mpii
    # r_shoulder (12) - l_hip (3) as the torso; everything shifted by 0.1 torso -> correct at 0.2, wrong at 0.05
    ts = torso_size(gt, 12, 3)
    assert ts[0] == pytest.approx(math.hypot(902.0 - 1040.0, 253.0 - 454.0))
    pred = gt + 0.1 * ts[:, None, None] * np.array([1.0, 0.0])
    assert pck(pred, gt, vis, ts, thr=0.2).mean == 1.0
    assert pck(pred, gt, vis, ts, thr=0.05).mean == 0.0


def test_registry_entries():
    assert PCKH.name == "pckh" and PCKH.direction == "higher" and PCKH.unit == "%"
    assert PCK.spec.name == "pck"


@pytest.mark.parametrize("bad, match", [
    ("joints15", "16 joints|16, 2"),
    ("shape", "same shape"),
    ("nan_target", "non-finite"),
    ("head0", "finite and > 0"),
    ("head_nan", "finite and > 0"),
    ("head_len", "one normaliser per person"),
    ("vis", "visibility mask"),
    ("convention", "unknown PCK convention"),
    ("thr", "threshold"),
    ("coords3", r"\(N, J, 2\)"),
])
def test_bad_inputs(mpii, bad, match):
    gt, vis = mpii
    pred, head, conv, thr = gt.copy(), HEAD.copy(), "mmpose", 0.5
    target = gt.copy()
    if bad == "joints15":
        pred, target, vis = pred[:, :15], target[:, :15], vis[:, :15]
        with pytest.raises(MetricError, match=match):
            pckh_mean(pred, target, vis, head)
        return
    if bad == "shape":
        pred = pred[:4]
    elif bad == "nan_target":
        target[1, 3] = np.nan
    elif bad == "head0":
        head[2] = 0.0
    elif bad == "head_nan":
        head[2] = np.nan
    elif bad == "head_len":
        head = head[:3]
    elif bad == "vis":
        vis = vis[:, :15]
    elif bad == "convention":
        conv = "matlab"
    elif bad == "thr":
        thr = -0.1
    elif bad == "coords3":
        pred = np.zeros((5, 16, 3))
        target = np.zeros((5, 16, 3))
    with pytest.raises(MetricError, match=match):
        pckh(pred, target, vis, head, convention=conv, thr=thr)


def test_the_substitute_factor_is_the_official_head_size_over_the_segment():
    """SEGMENT_TO_HEAD_SIZE measured again on the shipped MPII validation ground truth (2958 persons)."""
    from bench.io.mpii_mat import read_mpii_gt
    from bench.metrics.pck import SEGMENT_TO_HEAD_SIZE, head_size_from_boxes, head_size_from_segment
    from tests.conftest import SAMPLES

    gt = read_mpii_gt(SAMPLES / "mpii" / "mpii_gt_val.mat")
    official = head_size_from_boxes(gt.head_boxes.reshape(-1, 4))
    segment = head_size_from_segment(gt.joints, ~gt.missing, factor=1.0)
    ok = np.isfinite(segment) & (segment > 0)
    ratio = official[ok] / segment[ok]
    assert ok.sum() == 2932
    assert abs(np.median(ratio) - SEGMENT_TO_HEAD_SIZE) < 1e-4
    lo, hi = np.percentile(ratio, [5, 95])
    assert SEGMENT_TO_HEAD_SIZE - 1e-4 < lo <= hi < SEGMENT_TO_HEAD_SIZE + 1e-4
