"""pose-tracker: OKS + Hungarian linking keeps ids through a crossing; the oracle source; config errors."""

from __future__ import annotations

import numpy as np
import pytest

from bench.methods.pose_tracker import PoseTracker, PoseTrackerConfig, link_poses, oks_matrix
from bench.core.errors import ConfigError
from bench.geometry.skeletons import LAYOUTS
from bench.tasks.tracking import TrackingProtocol, TrackingTask
from bench.core.types import Episode

J = 17


def _crossing(T: int = 40) -> Episode:
    """Two dancers walking past each other: A left to right, B right to left, 25 px lower, different poses."""
    rng = np.random.default_rng(3)
    shape = rng.uniform(-30, 30, size=(2, J, 2))
    x = np.stack([np.linspace(40, 260, T), np.linspace(260, 40, T)], axis=1)   # (T, 2)
    j = shape[None] + np.stack([x, np.tile([100.0, 125.0], (T, 1))], axis=-1)[:, :, None, :]
    joints = np.concatenate([j, np.full((T, 2, J, 1), 2.0)], axis=-1)
    return Episode(id="cross", dataset="toy", subject="s", fps=30.0, skeleton=LAYOUTS["coco17"], joints2d=joints,
                   track_ids=np.tile([5, 9], (T, 1)), meta={"frame_moves": np.array(["spin"] * T, dtype=object)})


def test_ids_kept_through_a_crossing():
    ep = _crossing()
    method = PoseTracker(PoseTrackerConfig(joint_drop=0.0, person_miss=0.0), seed=0)
    (pred,) = method.predict([ep])
    task = TrackingTask(TrackingProtocol(bootstrap_resamples=20))
    ex = task.extras([ep], [pred])
    assert ex["clear"]["idsw"] == 0 and ex["joint_switches"] == 0
    assert len(np.unique(pred.track_ids[pred.track_ids >= 0])) == 2
    # without linking (every frame new ids) the same detections switch at every frame
    ids = [np.arange(2) + 2 * t for t in range(ep.joints2d.shape[0])]
    assert len({int(i) for a in ids for i in a}) == 2 * ep.joints2d.shape[0]


def test_linking_rules():
    a = np.array([[[0.0, 0], [10, 0], [0, 10]]])
    b = a + np.array([50.0, 0])
    assert oks_matrix(a, a, None)[0, 0] == pytest.approx(1.0)
    assert oks_matrix(a, b, None)[0, 0] < 1e-3
    # a person reappearing after a gap within max_age keeps its id; after a longer one it is new
    frames = [a, a[:0], a[:0], a]
    assert [f.tolist() for f in link_poses(frames, None, max_age=5)] == [[0], [], [], [0]]
    assert [f.tolist() for f in link_poses(frames, None, max_age=2)] == [[0], [], [], [1]]


def test_oracle_source_is_seeded_and_hides_slot_order():
    ep = _crossing()
    p1 = PoseTracker(seed=1).predict([ep])[0]
    p2 = PoseTracker(seed=1).predict([ep])[0]
    p3 = PoseTracker(seed=2).predict([ep])[0]
    np.testing.assert_array_equal(p1.joints2d, p2.joints2d)
    np.testing.assert_array_equal(p1.track_ids, p2.track_ids)
    assert not np.array_equal(np.nan_to_num(p1.joints2d), np.nan_to_num(p3.joints2d))
    dets = PoseTracker(PoseTrackerConfig(noise=0.0, joint_drop=0.0, person_miss=0.0)).detections(ep)
    first = [np.allclose(d[0, :, :2], ep.joints2d[t, 0, :, :2]) for t, d in enumerate(dets)]
    assert 0 < sum(first) < len(first)          # persons are shuffled within frames


def test_beats_unlinked_reference_on_dance_sim_like_noise():
    ep = _crossing(60)
    task = TrackingTask(TrackingProtocol(bootstrap_resamples=20))
    linked = PoseTracker(seed=0).predict([ep])
    unlinked = PoseTracker(PoseTrackerConfig(max_age=1, min_oks=0.999), seed=0).predict([ep])
    a = {m.name: m.value for m in task.score([ep], linked, seed=0)}
    b = {m.name: m.value for m in task.score([ep], unlinked, seed=0)}
    assert a["idf1"] > b["idf1"] and a["mota_joint"] > b["mota_joint"]


def test_config_errors():
    with pytest.raises(ConfigError, match="person_miss"):
        PoseTrackerConfig(person_miss=1.5)
    with pytest.raises(ConfigError, match="max_age"):
        PoseTrackerConfig(max_age=0)
    with pytest.raises(ConfigError, match="supports task 'tracking'"):
        PoseTracker().fit([], "fusion")
    with pytest.raises(Exception, match="no-such-pose"):
        PoseTracker(PoseTrackerConfig(pose_source="no-such-pose")).predict([_crossing(3)])
