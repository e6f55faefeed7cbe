"""The keypoints2d task: hand-computed scores, COCO parity through the task, perturbations, drops, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.core.errors import ConfigError, MethodError
from bench.metrics.coco import CocoKeypointDetections, evaluate_keypoints
from bench.datasets.registry import datasets
from bench.geometry.skeletons import COCO17, MPII16
from bench.tasks import TASKS
from bench.tasks.keypoints2d import KEYPOINTS2D_METRICS, Keypoints2DProtocol, Keypoints2DTask
from bench.tasks.perturbations import MotionBlur, Occlusion, PerturbedFrames, motion_blur_kernel
from bench.core.types import Episode, Prediction

FAST = {"bootstrap_resamples": 50, "oks_bootstrap_resamples": 20}


def _task(**kw) -> Keypoints2DTask:
    return Keypoints2DTask(Keypoints2DProtocol(**{**FAST, **kw}))


def _by_name(values):
    return {m.name: m for m in values}


def _gt_predictions(episodes, score=1.0):
    """The ground truth as a prediction: labelled joints exact, the rest NaN (persons without any: no detection)."""
    out = []
    for ep in episodes:
        j = np.array(ep.joints2d, dtype=float)
        j[j[..., 2] <= 0] = np.nan
        j[..., 2] = score
        out.append(Prediction(ep.id, joints2d=j, scores=np.full(j.shape[:2], score)))
    return out


@pytest.fixture(scope="module")
def coco_eps():
    return datasets.get("coco")().episodes()


def test_ground_truth_as_prediction_scores_one_on_the_coco_sample(coco_eps):
    task = _task(perturbations=())
    eps = task.prepare(coco_eps, 0)
    m = _by_name(task.score(eps, _gt_predictions(eps), 0))
    for name in ("oks_ap", "oks_ap50", "oks_ap75", "oks_apm", "oks_apl", "oks_ar", "oks_arm", "oks_arl",
                 "kp_accuracy", "kp_recall", "kp_f"):
        assert m[name].value == pytest.approx(1.0), name
    assert "pckh@0.5" not in m                     # COCO-17 has no head size
    assert m["oks_ap"].n == 4 and m["oks_ap"].unit_of_analysis == "image"
    assert "segment area" in m["oks_ap"].protocol and "ground-truth person boxes" in m["oks_ap"].protocol


def test_task_oks_equals_evaluate_keypoints_on_the_adapters_ground_truth(coco_eps):
    ds = datasets.get("coco")()
    gt = ds.ground_truth()
    rng = np.random.default_rng(3)
    preds, det_img, det_kp, det_score = [], [], [], []
    for ep in coco_eps:
        j = np.array(ep.joints2d, dtype=float)
        j[..., :2] += rng.normal(0.0, 6.0, j[..., :2].shape)
        s = rng.uniform(0.1, 1.0, j.shape[:2])
        j[0, :, 3] = np.nan                             # a joint no detection has: a miss in both
        j[..., 2] = 0.9
        preds.append(Prediction(ep.id, joints2d=j, scores=s))
        for p in range(j.shape[1]):
            det_img.append(ep.meta["image_id"])
            det_kp.append(j[0, p, :, :2])
            det_score.append(s[0, p])
    dets = CocoKeypointDetections(image_id=np.array(det_img), keypoints=np.array(det_kp).reshape(-1, 17, 2),
                                  score=np.array(det_score))
    want = evaluate_keypoints(gt, dets).as_dict()
    task = _task(perturbations=())
    got = _by_name(task.score(coco_eps, preds, 0))
    for f, v in want.items():
        if v > -1:
            assert got[f"oks_{f.lower()}"].value == pytest.approx(v, abs=1e-12), f


def _mpii_episode() -> Episode:
    j = np.zeros((1, 1, 16, 3))
    j[0, 0, :, 0] = np.arange(16) * 5.0 + 20.0
    j[0, 0, :, 1] = 50.0
    j[0, 0, 9, :2] = [40.0, 0.0]                        # head_top
    j[0, 0, 8, :2] = [40.0, 40.0 / 3]                   # upper_neck: head size 0.75 x 13.33 = 10 px
    j[..., 2] = 1.0
    return Episode("toy", "mpii", "", 0.0, MPII16, joints2d=j, boxes=np.array([[[0.0, 0.0, 100.0, 80.0]]]))


def test_pckh_and_keypoint_accuracy_recall_f_by_hand():
    ep = _mpii_episode()
    pred = np.array(ep.joints2d, dtype=float)
    pred[0, 0, 0:4, 0] += 3.0          # PCKh 0.3 < 0.5 correct; PCK 3 px < 0.05 x 100 px correct
    pred[0, 0, 4:8, 1] += 6.0          # PCKh 0.6 wrong; PCK 6 px wrong (6, 7 are outside the PCKh mean)
    pred[0, 0, 10:13, 0] -= 4.0        # correct for both
    pred[0, 0, 13, :2] = np.nan        # a miss: not emitted
    pred[..., 2] = 1.0
    task = _task(perturbations=())
    m = _by_name(task.score([ep], [Prediction("toy", joints2d=pred, scores=np.ones((1, 1)))], 0))
    # PCKh over the 14 joints without pelvis/thorax: wrong 4, 5, 13 -> 11 / 14
    assert m["pckh@0.5"].value == pytest.approx(100.0 * 11 / 14)
    assert "0.75 x the head_top-upper_neck segment" in m["pckh@0.5"].protocol
    # kp: 16 labelled, 15 emitted, correct = 16 - 4 (joints 4-7) - 1 (joint 13) = 11
    assert m["kp_accuracy"].value == pytest.approx(11 / 15)
    assert m["kp_recall"].value == pytest.approx(11 / 16)
    assert m["kp_f"].value == pytest.approx(22 / 31)
    assert "oks_ap" not in m                             # MPII-16 has no OKS sigmas

    pred[0, 0, 15, 2] = 0.1                              # below the score threshold: not emitted
    task = _task(perturbations=(), kp_score_thr=0.5)
    m = _by_name(task.score([ep], [Prediction("toy", joints2d=pred, scores=np.ones((1, 1)))], 0))
    assert m["kp_accuracy"].value == pytest.approx(10 / 14)
    assert m["kp_recall"].value == pytest.approx(10 / 16)
    assert m["pckh@0.5"].value == pytest.approx(100.0 * 11 / 14)   # PCKh ignores keypoint scores


def test_missing_predictions_are_misses_and_bad_shapes_are_reported(coco_eps):
    task = _task(perturbations=())
    m = _by_name(task.score(coco_eps, [], 0))
    assert m["oks_ap"].value == 0.0 and m["kp_recall"].value == 0.0
    bad = Prediction(coco_eps[0].id, joints2d=np.zeros((1, 2, 17, 3)))
    with pytest.raises(MethodError, match=r"expected joints2d of shape \(1, 1, 17, 3\)"):
        task.score(coco_eps, [bad], 0)


def test_bootstrap_intervals_are_seeded_and_bracket_the_value(coco_eps):
    task = _task(perturbations=())
    preds = _gt_predictions(coco_eps)
    for p in preds:
        p.joints2d[..., :2] += 4.0
    a, b = task.score(coco_eps, preds, 5), task.score(coco_eps, preds, 5)
    assert [(m.ci_low, m.ci_high) for m in a] == [(m.ci_low, m.ci_high) for m in b]
    for m in a:
        assert m.ci_low <= m.value + 1e-12 and m.value - 1e-12 <= m.ci_high, m.name


def test_prepare_adds_seeded_perturbed_copies(coco_eps):
    task = _task()
    eps = task.prepare(coco_eps[:2], 7)
    assert [e.id for e in eps] == ["785", "785@blur", "785@occlusion", "40083", "40083@blur", "40083@occlusion"]
    blur = eps[1]
    assert blur.condition["perturbation"] == "blur" and blur.source_id == "785"
    assert isinstance(blur.frames, PerturbedFrames) and len(blur.frames) == 1
    assert blur.joints2d is coco_eps[0].joints2d         # targets unchanged
    clean = coco_eps[0].frames[0]
    for kind_ep in eps[1:3]:
        img = kind_ep.frames[0]
        assert img.shape == clean.shape and img.dtype == np.uint8
        assert not np.array_equal(img, clean)                                  # the pixels change
        assert np.array_equal(img, kind_ep.frames()[0])                        # call, index, iterate agree
        assert np.array_equal(img, next(iter(kind_ep.frames)))
    again = task.prepare(coco_eps[:1], 7)[2].frames[0]
    other = task.prepare(coco_eps[:1], 8)[2].frames[0]
    assert np.array_equal(again, eps[2].frames[0]) and not np.array_equal(other, again)


def test_occlusion_covers_labelled_joints_with_patches_only_there():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    j = np.zeros((1, 1, 17, 3))
    j[0, 0, :, 0], j[0, 0, :, 1], j[0, 0, :, 2] = np.linspace(40, 120, 17), 60.0, 2.0
    ep = Episode("e", "toy", "", 0.0, COCO17, joints2d=j, boxes=np.array([[[30.0, 10.0, 100.0, 100.0]]]),
                 frames=lambda: img[None])
    occ = Occlusion(joint_frac=0.2, size_frac=0.1, jitter=0.0)
    out = PerturbedFrames(ep.frames, "occlusion", ep, 0, MotionBlur(), occ)[0]
    changed = (out != img).any(-1)
    ys = np.nonzero(changed)[0]
    # 0.2 x 17 -> 3 patches of 10 x 10 px centred on joints (row 60); nothing else is touched
    assert 0 < changed.sum() <= 3 * 100 and ys.min() >= 55 and ys.max() < 65
    hit = [k for k in range(17) if changed[60, round(float(j[0, 0, k, 0]))]]
    assert len(hit) >= 3
    assert np.array_equal(img, ep.frames()[0])                                  # the base frame is not modified


def test_motion_blur_kernel_and_blur():
    k = motion_blur_kernel(7, 0.0)
    assert k.shape == (7, 7) and k.sum() == pytest.approx(1.0) and np.count_nonzero(k[3]) == 7
    assert np.count_nonzero(motion_blur_kernel(7, 90.0)[:, 3]) == 7
    flat = np.full((40, 40, 3), 90, np.uint8)
    ep = Episode("e", "toy", "", 0.0, COCO17, joints2d=np.zeros((1, 0, 17, 3)), boxes=np.zeros((1, 0, 4)),
                 frames=lambda: flat[None])
    assert np.array_equal(PerturbedFrames(ep.frames, "blur", ep, 0, MotionBlur(), Occlusion())[0], flat)


def test_drops_are_clean_minus_perturbed(coco_eps):
    task = _task()
    eps = task.prepare(coco_eps, 0)
    preds = _gt_predictions(eps)
    for e, p in zip(eps, preds):
        if e.condition.get("perturbation") == "occlusion":
            p.joints2d[..., :2] += 1000.0                # far off: AP 0 on the occluded copies
    m = _by_name(task.score(eps, preds, 0))
    assert m["oks_ap_blur_drop"].value == pytest.approx(0.0)
    assert m["oks_ap_occlusion_drop"].value == pytest.approx(1.0)
    assert m["oks_ap_occlusion_drop"].direction == "lower"
    assert m["oks_ap"].value == pytest.approx(1.0)       # the clean numbers ignore the copies
    extras = task.extras(eps, preds)
    json.dumps(extras, allow_nan=False)
    assert extras["conditions"]["occlusion"]["oks"]["AP"] == pytest.approx(0.0)

    mp = [_mpii_episode()]
    mp = [Episode("toy", "mpii", "", 0.0, MPII16, joints2d=mp[0].joints2d, boxes=mp[0].boxes,
                  frames=lambda: np.zeros((1, 80, 100, 3), np.uint8))]
    eps = task.prepare(mp, 0)
    preds = _gt_predictions(eps)
    preds[1].joints2d[0, 0, :8, :2] += 50.0              # blurred copy: 6 of the 14 scored joints wrong
    m = _by_name(task.score(eps, preds, 0))
    assert m["pckh_blur_drop"].value == pytest.approx(100.0 * 6 / 14)
    assert m["pckh_occlusion_drop"].value == pytest.approx(0.0)


def test_posetrack_uses_head_boxes_and_the_box_area_substitute():
    eps = datasets.get("posetrack18")().episodes()
    task = _task(perturbations=())
    m = _by_name(task.score(eps, _gt_predictions(eps), 0))
    assert m["oks_ap"].value == pytest.approx(1.0) and m["pckh@0.5"].value == pytest.approx(100.0)
    assert "0.53 x GT box" in m["oks_ap"].protocol and "head boxes" in m["pckh@0.5"].protocol
    assert m["oks_ap"].n == 3 and m["oks_ap"].unit_of_analysis == "video"   # the unlabelled clip is not scored
    prepared = _task().prepare(eps, 0)
    assert [e.id for e in prepared if "@" in e.id and e.id.startswith("000001")] == []


def test_protocol_errors_and_hashes():
    with pytest.raises(ConfigError, match="ground-truth"):
        Keypoints2DProtocol(person_boxes="detector")
    with pytest.raises(ConfigError, match="perturbations"):
        Keypoints2DProtocol(perturbations=("fog",))
    with pytest.raises(ConfigError, match="length_frac"):
        MotionBlur(length_frac=0.0)
    with pytest.raises(ConfigError, match="joint_frac"):
        Occlusion(joint_frac=1.5)
    a, b = Keypoints2DTask(), Keypoints2DTask(Keypoints2DProtocol(blur=MotionBlur(length_frac=0.1)))
    assert a.protocol_hash() != b.protocol_hash() and a.inputs_hash() != b.inputs_hash()
    c = Keypoints2DTask(Keypoints2DProtocol(pck_thr=0.1))
    assert c.protocol_hash() != a.protocol_hash() and c.inputs_hash() == a.inputs_hash()
    ep = Episode("x", "toy", "", 0.0, COCO17, joints2d=np.zeros((1, 1, 17, 3)), boxes=np.zeros((1, 1, 4)))
    with pytest.raises(ConfigError, match="no frames to perturb"):
        Keypoints2DTask().prepare([ep], 0)


def test_declared_metrics_match_the_task_spec():
    spec = TASKS["keypoints2d"]
    if not spec.runnable:
        pytest.skip("TASKS['keypoints2d'] is not yet switched to this implementation")
    assert [m.name for m in spec.metrics] == [m.name for m in KEYPOINTS2D_METRICS]
    assert spec.primary == KEYPOINTS2D_METRICS[0].name
