"""The joint-angles task: inputs, targets, hand-computed scores, misses, curves."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from bench.core.errors import ConfigError, MethodError
from bench.geometry.angles import hip_knee_specs, joint_angles
from bench.metrics.angles import threshold_curves
from bench.geometry.skeletons import LAYOUTS
from bench.tasks.joint_angles import (
    JOINT_ANGLES_METRICS,
    JointAnglesProtocol,
    JointAnglesTask,
)
from bench.core.types import Episode, Prediction


def _ep(eid: str, subject: str, angles: np.ndarray) -> Episode:
    T = angles.shape[0]
    skel = LAYOUTS["coco17"]
    return Episode(id=eid, dataset="toy", subject=subject, fps=10.0, skeleton=skel,
                   joints3d=np.zeros((T, skel.num_joints, 3)), confidence=np.ones((T, skel.num_joints)),
                   angles=angles)


def _by_name(values):
    return {m.name: m for m in values}


def test_scores_hand_made_predictions():
    # Episode a (subject s1), 2 frames; episode b (subject s2), 2 frames. Target 90 degrees everywhere.
    t = np.full((2, 4), 90.0)
    a, b = _ep("a", "s1", t), _ep("b", "s2", t)
    pa = Prediction("a", angles=t + np.array([[3.0, 0, 0, 0], [4.0, 1, 0, 0]]),
                    angle_confidence=np.array([[1.0, 1, 1, 1], [1.0, 0.1, 1, 1]]))          # right hip frame 1: not detected
    pb = Prediction("b", angles=np.array([[90.0, 90, 100, np.nan], [90.0, 92, 80, 90]]),
                    angle_confidence=np.array([[0.2, 1, 1, 1], [0.19, 1, 1, 1]]))            # NaN angle: a miss
    m = _by_name(JointAnglesTask().score([a, b], [pa, pb], seed=0))
    # left hip: detected errors 3, 4 (a) and 0 (b frame 0; frame 1 has 0.19 < 0.2) -> sqrt(25/3)
    # right hip: 0 (a0), 0 (b0), 2 (b1) -> sqrt(4/3); left knee: 0, 0, 10, 10 -> sqrt(50); right knee: 0, 0, 0 -> 0
    expected = {"left_hip": np.sqrt(25 / 3), "right_hip": np.sqrt(4 / 3), "left_knee": np.sqrt(50.0), "right_knee": 0.0}
    for name, value in expected.items():
        assert m[f"angle_rmse_{name}"].value == pytest.approx(value)
    assert m["angle_rmse"].value == pytest.approx(np.mean(list(expected.values())))
    assert m["angle_detection_rate"].value == pytest.approx(13 / 16)                # 3 misses of 16
    assert [v.name for v in JointAnglesTask().score([a, b], [pa, pb], seed=0)] == [s.name for s in JOINT_ANGLES_METRICS]
    assert m["angle_rmse"].unit_of_analysis == "subject" and m["angle_rmse"].n == 2
    assert m["angle_rmse"].ci_low <= m["angle_rmse"].value <= m["angle_rmse"].ci_high
    assert "eps=0.2" in m["angle_rmse"].protocol


def test_agrees_with_the_pooled_threshold_curves():
    rng = np.random.default_rng(0)
    eps, preds = [], []
    for i in range(4):
        t = rng.uniform(60, 170, size=(30, 4))
        eps.append(_ep(f"e{i}", f"s{i % 2}", t))
        preds.append(Prediction(f"e{i}", angles=t + rng.normal(scale=5, size=t.shape), angle_confidence=rng.random(t.shape)))
    task = JointAnglesTask()
    m = _by_name(task.score(eps, preds, seed=0))
    rmse, rate = threshold_curves(np.concatenate([p.angles for p in preds]), np.concatenate([e.angles for e in eps]),
                                  np.concatenate([p.angle_confidence for p in preds]), np.array([0.2]))
    assert m["angle_rmse"].value == pytest.approx(rmse[0].mean())
    assert m["angle_rmse_right_knee"].value == pytest.approx(rmse[0, 3])
    assert m["angle_detection_rate"].value == pytest.approx(rate[0].mean())
    extras = task.extras(eps, preds)
    json.dumps(extras, allow_nan=False)
    i = extras["epsilons"].index(0.2)
    assert extras["rmse_vs_epsilon"]["left_hip"][i] == pytest.approx(rmse[0, 0])
    assert extras["detection_rate_vs_epsilon"]["mean"][i] == pytest.approx(rate[0].mean())


def test_misses_and_shape_errors():
    t = np.full((3, 4), 90.0)
    task = JointAnglesTask()
    m = _by_name(task.score([_ep("a", "s", t), _ep("b", "s", t)], [Prediction("a", angles=t + 1)], seed=0))
    assert m["angle_detection_rate"].value == pytest.approx(0.5)        # b missing: all its frames missed
    assert m["angle_rmse"].value == pytest.approx(1.0)                  # no scores: every finite angle claimed
    with pytest.raises(MethodError, match=r"expected predicted angles of shape \(3, 4\)"):
        task.score([_ep("a", "s", t)], [Prediction("a", angles=t[:, :2])], seed=0)
    with pytest.raises(MethodError, match="per-angle confidences"):
        task.score([_ep("a", "s", t)], [Prediction("a", angles=t, angle_confidence=np.ones((3, 1)))], seed=0)
    nothing = _by_name(task.score([_ep("a", "s", t)], [Prediction("a", angles=np.full_like(t, np.nan))], seed=0))
    assert np.isnan(nothing["angle_rmse"].value) and nothing["angle_detection_rate"].value == 0.0


def test_prepare_keeps_kinect_inputs_and_hides_the_truth():
    from bench.sim.simulate import simulate_episodes

    eps = simulate_episodes("gestures", subjects=1, reps=1, seed=0, classes=("Help",))
    (prep,) = JointAnglesTask().prepare(eps, seed=0)
    np.testing.assert_array_equal(prep.joints3d, eps[0].joints3d)
    np.testing.assert_array_equal(prep.angles, eps[0].angles)
    assert prep.joints3d_true is None and "sim_joints3d" not in prep.meta
    assert prep.meta["joint_angles_sensor"] == "recorded"


def test_prepare_simulates_a_kinect_for_clean_recordings():
    from bench.sim.simulate import simulate_episodes

    eps = simulate_episodes("gestures", subjects=1, reps=1, seed=0, classes=("Help",), kinect=False)
    clean = replace(eps[0], angles=None)
    task = JointAnglesTask()
    (a,) = task.prepare([clean], seed=0)
    (b,) = task.prepare([clean], seed=0)
    (c,) = task.prepare([clean], seed=1)
    assert a.confidence.shape == (clean.num_frames, 17) and set(np.unique(a.confidence)) <= {0.0, 0.5, 1.0}
    np.testing.assert_array_equal(a.joints3d, b.joints3d)                 # seeded by (seed, episode id)
    assert not np.array_equal(np.nan_to_num(a.joints3d), np.nan_to_num(c.joints3d))
    np.testing.assert_allclose(a.angles, joint_angles(clean.joints3d, hip_knee_specs(clean.skeleton)))
    assert a.meta["joint_angles_sensor"] == "simulated KinectModel"
    assert task.inputs_hash() != JointAnglesTask(JointAnglesProtocol(sensor_distance=3.0)).inputs_hash()
    assert task.protocol_hash() != JointAnglesTask(JointAnglesProtocol(epsilon=0.5)).protocol_hash()
    with pytest.raises(ConfigError, match="epsilon in"):
        JointAnglesProtocol(epsilon=1.5)
    recorded = simulate_episodes("gestures", subjects=1, reps=1, seed=0, classes=("Help",))[0]
    no_truth = replace(recorded, angles=None, meta={}, joints3d_true=None)   # a real Kinect file: no truth
    (d,) = task.prepare([no_truth], seed=0)
    assert d.meta["joint_angles_sensor"].startswith("simulated KinectModel on the recorded skeleton")
    np.testing.assert_allclose(d.angles, joint_angles(recorded.joints3d, hip_knee_specs(recorded.skeleton)))
    with pytest.raises(ConfigError, match="has no joints3d"):
        task.prepare([replace(clean, joints3d=None)], seed=0)


def test_detection_rate_falls_as_epsilon_rises():
    from bench.methods.joint_angles import AnglesRaw
    from bench.sim.simulate import simulate_episodes

    task = JointAnglesTask()
    eps = task.prepare(simulate_episodes("gestures", subjects=3, reps=1, seed=0), seed=0)
    extras = task.extras(eps, AnglesRaw().predict(eps))
    rate = np.array(extras["detection_rate_vs_epsilon"]["mean"])
    rmse = np.array([np.nan if v is None else v for v in extras["rmse_vs_epsilon"]["mean"]])
    grid = np.array(extras["epsilons"])
    assert (np.diff(rate) <= 1e-12).all() and rate[0] > rate[grid == 0.6][0] > 0
    # the Kinect's inferred joints (confidence 0.5) are the noisier ones: rejecting them lowers the RMSE (Fig. 5)
    assert rmse[grid == 0.6][0] < rmse[grid == 0.2][0]


def test_declared_metrics_match_the_task_module():
    from bench.tasks import TASKS
    from bench.tasks.joint_angles import JOINT_ANGLES_METRICS

    assert tuple(TASKS["joint-angles"].metrics) == tuple(JOINT_ANGLES_METRICS)
