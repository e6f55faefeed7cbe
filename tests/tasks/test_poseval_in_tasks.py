"""PoseTrack's own numbers inside the tasks: keypoints2d's ``poseval_ap`` and tracking's ``mota_joint`` on
posetrack18 are the numbers ``bench score posetrack`` gives for the same annotation and result files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from bench.datasets.registry import datasets
from bench.geometry.skeletons import COCO17
from bench.metrics.posetrack_eval import JOINT_LABELS
from bench.report.score import score_posetrack
from bench.tasks.keypoints2d import Keypoints2DProtocol, Keypoints2DTask
from bench.tasks.tracking import TrackingProtocol, TrackingTask
from bench.core.types import Episode, Prediction
from tests.conftest import SAMPLES
from tests.report.test_score_posetrack import _three_frame_video

VAL = SAMPLES / "posetrack18" / "annotations" / "val"
TASK = Keypoints2DTask(Keypoints2DProtocol(perturbations=(), bootstrap_resamples=50, oks_bootstrap_resamples=50))


def _labelled_episodes() -> list[Episode]:
    return [ep for ep in datasets.get("posetrack18")().episodes() if ep.labelled.any()]


def _noisy_predictions(episodes: list[Episode], seed: int) -> list[Prediction]:
    """GT keypoints moved by seeded noise of up to 0.8 head sizes (some joints inside PCKh 0.5, some not), seeded
    distinct scores, one joint per person missing; no prediction at all for every third annotated person."""
    rng = np.random.default_rng(seed)
    out = []
    for ep in episodes:
        j = np.array(ep.joints2d, dtype=float)
        hs = 0.6 * np.hypot(ep.head_boxes[..., 2], ep.head_boxes[..., 3])          # (T, P)
        j[..., :2] += rng.uniform(-0.8, 0.8, j.shape[:3] + (2,)) * hs[..., None, None]
        j[..., 2] = rng.uniform(0.01, 1.0, j.shape[:3])
        t_n, p_n = j.shape[:2]
        j[np.arange(t_n)[:, None], np.arange(p_n)[None], rng.integers(0, 17, (t_n, p_n))] = np.nan
        j[:, ::3] = np.nan
        out.append(Prediction(ep.id, joints2d=j, scores=np.ones((t_n, p_n))))
    return out


def _write_predictions(episodes: list[Episode], predictions: list[Prediction], dst: Path, gt_dir: Path = VAL) -> None:
    """Each prediction as a PoseTrack18 result file beside its GT file: one annotation per predicted slot (track id:
    the prediction's, else the slot index)."""
    dst.mkdir()
    by_id = {p.episode_id: p for p in predictions}
    for ep in episodes:
        gt = json.loads((gt_dir / ep.meta["annotation_file"]).read_text())
        pj = by_id[ep.id].joints2d
        ids = by_id[ep.id].track_ids
        anns = []
        for t, iid in enumerate(ep.meta["image_ids"]):
            for p in range(pj.shape[1]):
                kp = pj[t, p]
                if not np.isfinite(kp[:, :2]).any() or (ids is not None and ids[t, p] < 0):
                    continue
                xyv = np.where(np.isfinite(kp[:, :2]), kp[:, :2], 0.0)
                v = np.isfinite(kp[:, :2]).all(-1).astype(float)
                anns.append({"image_id": int(iid), "track_id": int(p if ids is None else ids[t, p]), "category_id": 1,
                             "keypoints": np.column_stack([xyv, v]).reshape(-1).tolist(),
                             "scores": np.where(np.isfinite(kp[:, 2]), kp[:, 2], 0.0).tolist()})
        (dst / ep.meta["annotation_file"]).write_text(json.dumps({**gt, "annotations": anns}))


def test_the_ground_truth_scores_100():
    eps = _labelled_episodes()
    j = [np.where((np.array(ep.joints2d)[..., 2:] > 0), np.array(ep.joints2d), np.nan) for ep in eps]
    preds = [Prediction(ep.id, joints2d=x, scores=np.ones(x.shape[:2])) for ep, x in zip(eps, j)]
    m = {v.name: v for v in TASK.score(eps, preds, 0)}
    assert m["poseval_ap"].value == pytest.approx(100.0) and m["poseval_ap"].unit == "%"
    assert "poseval evaluateAP" in m["poseval_ap"].protocol and m["poseval_ap"].n == 3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_poseval_ap_equals_bench_score_posetrack_on_the_same_files(seed, tmp_path):
    eps = _labelled_episodes()
    preds = _noisy_predictions(eps, seed)
    _write_predictions(eps, preds, tmp_path / "pred")
    files = score_posetrack(VAL, tmp_path / "pred")
    m = {v.name: v for v in TASK.score(eps, preds, seed)}
    assert 0.0 < m["poseval_ap"].value < 100.0                       # the noise leaves some joints wrong
    assert m["poseval_ap"].value == pytest.approx(files["AP[Total]"], abs=1e-9)
    assert m["poseval_ap"].ci_low <= m["poseval_ap"].value <= m["poseval_ap"].ci_high
    per_joint = TASK.extras(eps, preds)["conditions"]["clean"]["poseval"]
    for label in JOINT_LABELS:
        a, b = per_joint["ap"][label], files[f"AP[{label}]"]
        assert (a is None and np.isnan(b)) or a == pytest.approx(b, abs=1e-9), label
    assert per_joint["ap_columns"]["Head"] == pytest.approx(files["AP[Head]"], abs=1e-9)


def test_layouts_without_poseval_joints_report_none():
    ep = Episode("x", "coco", "", 0.0, COCO17, joints2d=np.ones((1, 1, 17, 3)), boxes=np.array([[[0, 0, 5, 5.]]]))
    m = {v.name for v in TASK.score([ep], [Prediction("x", joints2d=np.ones((1, 1, 17, 3)))], 0)}
    assert "oks_ap" in m and "poseval_ap" not in m


def test_a_person_without_a_head_box_leaves_poseval_ap_out():
    eps = _labelled_episodes()
    hb = np.array(eps[0].head_boxes)
    hb[eps[0].labelled, 0] = np.nan
    eps[0] = Episode(**{**{f: getattr(eps[0], f) for f in eps[0].__dataclass_fields__}, "head_boxes": hb})
    preds = _noisy_predictions(eps, 0)
    assert "poseval_ap" not in {v.name for v in TASK.score(eps, preds, 0)}


def _video_root(tmp_path: Path) -> Path:
    """The PoseTrack18 sample with its 11-person video as 3 labelled frames (the frame repeated, shifted)."""
    root = tmp_path / "posetrack"
    shutil.copytree(SAMPLES / "posetrack18" / "images", root / "images")
    shutil.copytree(VAL, root / "annotations" / "val")
    name = "012834_mpii_test.json"
    _three_frame_video(VAL / name, root / "annotations" / "val" / name)
    return root


@pytest.mark.parametrize("seed", [0, 1])
def test_tracking_mota_joint_equals_bench_score_posetrack_on_the_same_files(seed, tmp_path):
    root = _video_root(tmp_path)
    eps = [ep for ep in datasets.get("posetrack18")(root).episodes() if ep.labelled.any()]
    assert max(ep.num_frames for ep in eps) == 3
    preds = []
    rng = np.random.default_rng(seed)
    for p in _noisy_predictions(eps, seed):
        ep = next(e for e in eps if e.id == p.episode_id)
        ids = np.where(np.isfinite(p.joints2d[..., 0]).any(-1), np.arange(p.joints2d.shape[1]), -1)
        ids[ep.track_ids < 0] = -1
        if ep.num_frames == 3:                   # two identity swaps in the last scored frames
            a, b = rng.choice(np.flatnonzero(ids[1] >= 0), 2, replace=False)
            ids[1:, [a, b]] = ids[1:, [b, a]]
        preds.append(Prediction(p.episode_id, joints2d=p.joints2d, scores=p.scores, track_ids=ids))
    _write_predictions(eps, preds, tmp_path / "pred", root / "annotations" / "val")
    files = score_posetrack(root / "annotations" / "val", tmp_path / "pred")
    task = TrackingTask(TrackingProtocol(bootstrap_resamples=50))
    m = {v.name: v for v in task.score(eps, preds, seed)}
    assert files["tracked_frames"] == 2 and 0.0 < files["switches"]
    assert m["mota_joint"].value == pytest.approx(files["MOTA[Total]"], abs=1e-9)
    assert "poseval's 15 joints" in m["mota_joint"].protocol
    per_joint = task.extras(eps, preds)["mota_per_joint"]
    for name, label in zip(per_joint, JOINT_LABELS):
        a, b = per_joint[name], files[f"MOTA[{label}]"]
        assert (a is None and np.isnan(b)) or a == pytest.approx(b, abs=1e-9), label
