"""BlazePose (MediaPipe Tasks, bundled model): config errors, layout maps, crops, and real-image checks.

The real-image tests run the bundled model on the shipped COCO, MPII and PoseTrack18 samples through the
keypoints2d task (with its blur/occlusion copies); they skip where MediaPipe or the model file is missing.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from bench.methods.blazepose import BlazePose, BlazePoseConfig, crop_square
from bench.core.errors import ConfigError
from bench.datasets.registry import datasets
from bench.geometry.skeletons import COCO17, MPII16, POSETRACK17, coco17_to_layout
from bench.tasks.keypoints2d import Keypoints2DProtocol, Keypoints2DTask
from bench.core.types import Episode


def _have_model() -> bool:
    try:
        import mediapipe  # noqa: F401
        BlazePoseConfig().resolved_model_path()
    except (ImportError, ConfigError):
        return False
    return True


needs_model = pytest.mark.skipif(not _have_model(), reason="needs mediapipe and models/pose_landmarker_full.task")
TASK = Keypoints2DTask(Keypoints2DProtocol(bootstrap_resamples=200, oks_bootstrap_resamples=50))


def test_config_errors():
    with pytest.raises(ConfigError, match="box_margin"):
        BlazePoseConfig(box_margin=0.5)
    with pytest.raises(ConfigError, match="running_mode"):
        BlazePoseConfig(running_mode="stream")
    with pytest.raises(ConfigError, match="min_tracking_confidence"):
        BlazePoseConfig(min_tracking_confidence=2.0)
    with pytest.raises(ConfigError, match=r"model bundle not found: expected .*nope\.task"):
        BlazePoseConfig(model_path="models/nope.task").resolved_model_path()


def test_missing_mediapipe_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "mediapipe", None)      # makes `import mediapipe` raise ImportError
    ep = datasets.get("coco")().episodes()[0]
    with pytest.raises(ConfigError, match=r"hri-bench\[mediapipe\]"):
        BlazePose().predict([ep])


def test_layout_maps_leave_joints_without_a_coco_counterpart_nan():
    coco = np.arange(17 * 3, dtype=float).reshape(17, 3)
    mpii = coco17_to_layout(coco, MPII16)
    assert np.isnan(mpii[[6, 7, 8, 9], :2]).all() and (mpii[[6, 7, 8, 9], 2] == 0).all()
    assert np.array_equal(mpii[MPII16.index("l_shoulder")], coco[COCO17.index("left_shoulder")])
    assert np.array_equal(mpii[MPII16.index("r_ankle")], coco[COCO17.index("right_ankle")])
    pt = coco17_to_layout(coco, POSETRACK17)
    assert np.isnan(pt[[1, 2], :2]).all() and np.array_equal(pt[0], coco[0]) and np.array_equal(pt[5:], coco[5:])
    assert np.array_equal(coco17_to_layout(coco, COCO17), coco)


def test_crop_square_maps_crop_coordinates_back_to_the_image():
    img = np.zeros((100, 200, 3), np.uint8)
    img[40, 150] = 255
    crop, x0, y0, side = crop_square(img, np.array([130.0, 20.0, 40.0, 60.0]), 1.25, 64)
    assert crop.shape == (64, 64, 3) and side == 75.0 and (x0, y0) == (112.0, 12.0)
    v, u = np.unravel_index(np.argmax(crop[..., 0]), crop.shape[:2])
    assert abs(x0 + (u + 0.5) / 64 * side - 150.5) < 1.5 and abs(y0 + (v + 0.5) / 64 * side - 40.5) < 1.5
    # a box at the border: the outside is zero padding
    crop, x0, y0, side = crop_square(np.full((50, 50, 3), 9, np.uint8), np.array([-10.0, -10.0, 30.0, 30.0]), 1.0, 30)
    assert crop[0, 0].tolist() == [0, 0, 0] and crop[-1, -1].tolist() == [9, 9, 9]


@pytest.fixture(scope="module")
def coco_run():
    eps = TASK.prepare(datasets.get("coco")().episodes(), 0)
    return eps, BlazePose().predict(eps)


@needs_model
def test_finds_the_skier_in_785_with_the_nose_near_the_reference(coco_run):
    eps, preds = coco_run
    assert eps[0].id == "785" and preds[0].joints2d.shape == (1, 1, 17, 3)
    nose = preds[0].joints2d[0, 0, 0]
    # MediaPipe's own full-image result on this photo is (364, 84); the annotation's nose is (367, 81)
    assert np.hypot(nose[0] - 367.0, nose[1] - 81.0) < 8.0
    assert nose[2] > 0.9 and 0.5 < preds[0].scores[0, 0] <= 1.0


@needs_model
def test_coco_sample_scores_are_finite(coco_run):
    eps, preds = coco_run
    m = {v.name: v for v in TASK.score(eps, preds, 0)}
    for name in ("oks_ap", "oks_ap50", "oks_ar", "kp_accuracy", "kp_recall", "kp_f", "oks_ap_blur_drop",
                 "oks_ap_occlusion_drop"):
        assert np.isfinite(m[name].value), name
    assert 0.2 < m["oks_ap"].value <= 1.0 and m["oks_ap"].ci_low <= m["oks_ap"].value <= m["oks_ap"].ci_high


@needs_model
def test_mpii_and_posetrack_samples_score_in_their_layouts():
    mpii = TASK.prepare(datasets.get("mpii")().episodes(), 0)
    preds = BlazePose().predict(mpii)
    assert preds[0].joints2d.shape == (1, 1, 16, 3) and np.isnan(preds[0].joints2d[0, 0, [8, 9], 0]).all()
    m = {v.name: v for v in TASK.score(mpii, preds, 0)}
    assert np.isfinite(m["pckh@0.5"].value) and 0.0 < m["pckh@0.5"].value <= 100.0 * 12 / 14 + 1e-9
    assert np.isfinite(m["pckh_blur_drop"].value)

    pt = Keypoints2DTask(Keypoints2DProtocol(perturbations=(), oks_bootstrap_resamples=20))
    eps = pt.prepare(datasets.get("posetrack18")().episodes(), 0)
    preds = BlazePose().predict(eps)
    assert preds[2].joints2d.shape == eps[2].joints2d.shape and preds[3].joints2d.shape == (5, 0, 17, 3)
    m = {v.name: v for v in pt.score(eps, preds, 0)}
    assert np.isfinite(m["oks_ap"].value) and np.isfinite(m["pckh@0.5"].value)


@needs_model
def test_video_mode_tracks_a_clip_and_matches_image_mode(coco_run):
    ep = datasets.get("coco")().episodes()[0]
    img = ep.frames[0]
    clip = Episode("clip", "toy", "", 30.0, COCO17, joints2d=np.repeat(ep.joints2d, 3, axis=0),
                   boxes=np.repeat(ep.boxes, 3, axis=0), track_ids=np.zeros((3, 1), int),
                   frames=lambda: np.stack([img] * 3))
    video = BlazePose().predict([clip])[0]
    assert video.joints2d.shape == (3, 1, 17, 3) and np.isfinite(video.joints2d[..., :2]).all()
    still = coco_run[1][0].joints2d[0, 0, :, :2]
    assert np.abs(video.joints2d[0, 0, :, :2] - still).max() < 1e-6        # first frame: the detector path
    assert np.median(np.linalg.norm(video.joints2d[2, 0, :, :2] - still, axis=-1)) < 10.0


@needs_model
def test_deterministic_and_latency_step(coco_run):
    ep = datasets.get("coco")().episodes()[0]
    a = BlazePose().predict([ep])[0]
    assert np.array_equal(a.joints2d, coco_run[1][0].joints2d, equal_nan=True)
    step = BlazePose().latency_step(ep)
    coco, score = step()
    assert coco.shape == (17, 3) and np.isfinite(score)


@needs_model
def test_pose_tracker_on_blazepose_poses_with_the_gt_joints_hidden(coco_run):
    """The tracker's BlazePose source sees frames and boxes only; the frame count comes from the boxes."""
    from dataclasses import replace

    from bench.methods.pose_tracker import PoseTracker, PoseTrackerConfig
    from bench.run.runner import preset_config

    assert preset_config(PoseTracker, "blazepose") == PoseTrackerConfig.blazepose()
    ep = TASK.prepare(datasets.get("coco")().episodes(), 0)[0]
    hidden = replace(ep, joints2d=None, track_ids=None)
    (pred,) = BlazePose().predict([hidden])
    assert pred.joints2d.shape == ep.joints2d.shape and np.isfinite(pred.joints2d[..., :2]).any()
    tracker = PoseTracker(PoseTrackerConfig.blazepose())
    (tracked,) = tracker.predict([ep])
    assert tracked.joints2d.shape[0] == 1 and (tracked.track_ids[0] >= 0).sum() >= 1


def test_mediapipes_own_log_lines_are_set_aside(tmp_path):
    """MediaPipe's C++ runtime prints dozens of INFO/WARNING lines per model load; a run shows one line instead."""
    import os
    import subprocess

    out = subprocess.run([sys.executable, "-m", "bench.cli", "run", "blazepose", "coco", "--limit", "1", "--store",
                          str(tmp_path / "s")], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "COLUMNS": "200"})
    assert out.returncode == 0, out.stderr
    assert "Sparsity tensors" not in out.stderr and "DestroyAccelerator" not in out.stderr   # load and teardown
    assert out.stderr.count("MediaPipe's runtime logged") == 1
