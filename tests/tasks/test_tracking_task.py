"""The tracking task on hand-made videos: perfect tracks, an identity swap, misses, head sizes, errors."""

from __future__ import annotations

import numpy as np
import pytest

from bench.core.errors import ConfigError, MethodError
from bench.geometry.skeletons import LAYOUTS
from bench.tasks import TASKS
from bench.tasks.tracking import (PAPER_MOVES, TRACKING_METRICS, TrackingProtocol, TrackingTask,
                                  substitute_head_sizes)
from bench.core.types import Episode, Prediction

J = 17


def _video(T: int = 4, eid: str = "v", move: str = "jump") -> Episode:
    """Two dancers 200 px apart whose wrists wave (so the pose curve has an amplitude)."""
    rng = np.random.default_rng(0)
    base = rng.uniform(0, 60, size=(2, J, 2)) + np.array([[[50.0, 50.0]], [[250.0, 50.0]]])
    j = np.repeat(base[None], T, axis=0)                                   # (T, 2, J, 2)
    j[:, :, 9:11, 1] += 20 * np.sin(np.arange(T))[:, None, None]            # wrists
    joints = np.concatenate([j, np.full((T, 2, J, 1), 2.0)], axis=-1)
    ids = np.tile(np.array([3, 7]), (T, 1))
    return Episode(id=eid, dataset="toy", subject="s", fps=30.0, skeleton=LAYOUTS["coco17"], joints2d=joints,
                   track_ids=ids, meta={"frame_moves": np.array([move] * T, dtype=object)})


def _values(ep: Episode, pred: Prediction, **proto) -> dict[str, float]:
    task = TrackingTask(TrackingProtocol(bootstrap_resamples=50, **proto))
    return {m.name: m.value for m in task.score([ep], [pred], seed=0)}


def test_perfect_tracks_score_100():
    ep = _video()
    v = _values(ep, Prediction(ep.id, joints2d=ep.joints2d.copy(), track_ids=np.array([[10, 20]] * 4)))
    assert v["mota_joint"] == pytest.approx(100)
    assert v["mota"] == pytest.approx(100) and v["idf1"] == pytest.approx(100)
    assert v["track_acc_jump"] == pytest.approx(100)
    assert v["curve_fit_rate"] == pytest.approx(100) and v["curve_fit_rate_dtw"] == pytest.approx(100)
    assert v["curve_dtw"] == pytest.approx(0)
    assert "track_acc_spin" not in v          # no spin frames: the metric is left out, not reported as 0


def test_swapped_id_counts_switches():
    ep = _video()
    ids = np.array([[10, 20], [10, 20], [20, 10], [20, 10]])                # ids swap from frame 2 on
    v = _values(ep, Prediction(ep.id, joints2d=ep.joints2d.copy(), track_ids=ids))
    # poseval (last frame skipped): frames 0-2, 2 GT per frame -> 6 objects per joint, 2 switches
    assert v["mota_joint"] == pytest.approx(100 * (1 - 2 / 6))
    # CLEAR over 4 frames: 8 GT, 2 IDSW at frame 2 (frame 3 continues the new ids)
    assert v["mota"] == pytest.approx(75)
    # IDF1: each GT track overlaps each predicted track for 2 frames -> IDTP 4 of 8
    assert v["idf1"] == pytest.approx(50)
    # frames 0 and 1 correct, frame 2 all switches; frame 3 not scored
    assert v["track_acc_jump"] == pytest.approx(100 * 2 / 3)
    task = TrackingTask(TrackingProtocol(bootstrap_resamples=10))
    ex = task.extras([ep], [Prediction(ep.id, joints2d=ep.joints2d.copy(), track_ids=ids)])
    assert ex["clear"]["idsw"] == 2 and ex["joint_switches"] == 2 * J


def test_missed_person_and_displaced_joints():
    ep = _video()
    j = ep.joints2d.copy()
    j[:, 1] = np.nan                                                      # second dancer never predicted
    v = _values(ep, Prediction(ep.id, joints2d=j, track_ids=np.array([[1, -1]] * 4)))
    assert v["mota_joint"] == pytest.approx(50)
    assert v["mota"] == pytest.approx(50) and v["idf1"] == pytest.approx(100 * 4 / (4 + 2))
    assert v["curve_fit_rate"] == pytest.approx(50)                       # the missed track's frames misfit
    far = ep.joints2d.copy()
    far[..., 0] += 1000                                                   # every joint far outside PCKh
    v = _values(ep, Prediction(ep.id, joints2d=far, track_ids=np.array([[1, 2]] * 4)))
    assert v["mota_joint"] == pytest.approx(-100) and v["mota"] == pytest.approx(-100)


def test_head_size_substitute_and_head_boxes():
    ep = _video()
    hs = substitute_head_sizes(ep)
    names = ep.skeleton.joints
    p = ep.joints2d[0, 0, :, :2]
    sh = (p[names.index("left_shoulder")] + p[names.index("right_shoulder")]) / 2
    hip = (p[names.index("left_hip")] + p[names.index("right_hip")]) / 2
    assert hs[0, 0] == pytest.approx(0.33 * np.linalg.norm(sh - hip))
    # with head boxes the PoseTrack head size is used: a 1 px head makes every 5 px offset a miss
    from dataclasses import replace
    boxed = replace(ep, head_boxes=np.tile([0, 0, 1.0, 1.0], (4, 2, 1)))
    shifted = ep.joints2d.copy()
    shifted[..., 0] += 5
    v = _values(boxed, Prediction(ep.id, joints2d=shifted, track_ids=np.array([[1, 2]] * 4)))
    assert v["mota_joint"] == pytest.approx(-100)


def test_bootstrap_over_videos_and_metric_list():
    eps = [_video(eid=f"v{i}", move=m) for i, m in enumerate(PAPER_MOVES)]
    preds = [Prediction(e.id, joints2d=e.joints2d.copy(), track_ids=np.array([[1, 2]] * 4)) for e in eps]
    preds[0] = Prediction(eps[0].id, joints2d=eps[0].joints2d.copy(), track_ids=np.array([[1, 2], [1, 2], [2, 1], [2, 1]]))
    out = TrackingTask(TrackingProtocol(bootstrap_resamples=200)).score(eps, preds, seed=1)
    names = [m.name for m in out]
    assert names == [m.name for m in TRACKING_METRICS]                     # every metric, in the declared order
    mj = out[0]
    assert mj.n == 3 and mj.unit_of_analysis == "video" and mj.ci_low <= mj.value <= mj.ci_high
    # the ranked metrics keep per-video scores under the videos' ids (what a paired test matches records on)
    for m in out:
        if m.per_unit is not None:
            assert list(m.per_unit.ids) == [e.id for e in eps], m.name
    assert {m.name for m in TASKS["tracking"].metrics} <= set(names)
    again = TrackingTask(TrackingProtocol(bootstrap_resamples=200)).score(eps, preds, seed=1)
    assert [(m.value, m.ci_low) for m in again] == [(m.value, m.ci_low) for m in out]


def test_values_are_the_scores_values_without_the_bootstraps():
    eps = [_video(eid=f"v{i}", move=m) for i, m in enumerate(PAPER_MOVES)]
    preds = [Prediction(e.id, joints2d=e.joints2d.copy(), track_ids=np.array([[1, 2]] * 4)) for e in eps]
    preds[1] = Prediction(eps[1].id, joints2d=eps[1].joints2d + 3.0, track_ids=np.array([[1, 2], [2, 1], [2, 1], [1, 2]]))
    task = TrackingTask(TrackingProtocol(bootstrap_resamples=100))
    scored = task.score(eps, preds, seed=0)
    assert task.values(eps, preds) == {m.name: m.value for m in scored}      # bit for bit, every metric
    assert all(np.isfinite(m.ci_low) for m in scored)


def test_errors():
    ep = _video()
    task = TrackingTask()
    with pytest.raises(MethodError, match="no joints2d/track_ids prediction"):
        task.score([ep], [], seed=0)
    with pytest.raises(MethodError, match="expected joints2d"):
        task.score([ep], [Prediction(ep.id, joints2d=np.zeros((3, 2, J, 3)), track_ids=np.zeros((3, 2)))], seed=0)
    from dataclasses import replace
    with pytest.raises(ConfigError, match="no joints2d/track_ids"):
        task.prepare([replace(ep, track_ids=None)], seed=0)
    with pytest.raises(ConfigError, match="tracking protocol"):
        TrackingTask(TrackingProtocol(iou=0))
    assert TrackingTask().protocol_hash() != TrackingTask(TrackingProtocol(pckh=0.2)).protocol_hash()
