"""The fusion vertical slice on the real AIST++ sequence: streams, causality, and the EKF against hold-last."""

from dataclasses import replace

import numpy as np
import pytest

from bench.methods.ekf import EKF, ConstantVelocityFilter, EKFConfig
from bench.methods.hold_last import HoldLast
from bench.sensors.streams import SmartphoneFullBody
from bench.tasks.fusion import FusionProtocol, FusionTask


@pytest.fixture(scope="module")
def default_run(aistpp_episodes):
    task = FusionTask()
    eps = task.prepare(aistpp_episodes, seed=0)
    scores = {m.name: {s.name: s.value for s in task.score(eps, m().predict(eps), seed=0)} for m in (HoldLast, EKF)}
    return task, eps, scores


def test_streams_follow_the_protocol(default_run):
    task, eps, _ = default_run
    assert [e.condition["delay"] for e in eps] == ["100ms", "400ms"]
    for ep in eps:
        assert ep.fps == 30.0 and ep.num_frames == 360
        up, full = ep.stream("upper"), ep.stream("full")
        assert up.delay == 0.0 and len(up.joint_index) == 13 and full.joints.shape == (360, 17, 3)
        # the headset is accurate, the phone noisier
        up_err = np.linalg.norm(up.joints - ep.joints3d[:, list(up.joint_index)], axis=-1).mean()
        full_err = np.linalg.norm(full.joints - ep.joints3d, axis=-1).mean()
        assert up_err < 0.012 < 0.03 < full_err
    assert eps[0].stream("full").delay == pytest.approx(0.1) and eps[1].stream("full").delay == pytest.approx(0.4)


def test_streams_are_seeded(aistpp_episodes):
    a = FusionTask().prepare(aistpp_episodes, seed=3)[0].stream("full").joints
    b = FusionTask().prepare(aistpp_episodes, seed=3)[0].stream("full").joints
    c = FusionTask().prepare(aistpp_episodes, seed=4)[0].stream("full").joints
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize("method", [HoldLast, EKF])
def test_methods_are_causal(default_run, method):
    """Changing what arrives after frame k must not change the output at frame k."""
    _, eps, _ = default_run
    ep = eps[1]  # 400 ms: 12 frames of delay
    k = 200
    base = method().predict([ep])[0].joints3d
    up, full = ep.stream("upper"), ep.stream("full")
    up2 = replace(up, joints=up.joints.copy())
    full2 = replace(full, joints=full.joints.copy())
    up2.joints[k + 1:] += 1.0
    full2.joints[k - 12 + 1:] += 1.0      # full-body frames that arrive after frame k
    changed = method().predict([replace(ep, streams=(up2, full2))])[0].joints3d
    np.testing.assert_allclose(changed[: k + 1], base[: k + 1], atol=1e-12)
    assert not np.allclose(changed[k + 1:], base[k + 1:])


def test_ekf_beats_hold_last_with_an_accurate_full_body_stream(aistpp_episodes):
    """With a precise (1 mm) delayed stream, extrapolating by the constant-velocity model beats holding."""
    task = FusionTask(FusionProtocol(full=SmartphoneFullBody(noise_std=0.001, drift_std=0.0)))
    eps = task.prepare(aistpp_episodes, seed=0)
    hold = {m.name: m.value for m in task.score(eps, HoldLast().predict(eps), 0)}
    ekf = {m.name: m.value for m in task.score(eps, EKF().predict(eps), 0)}
    assert ekf["mpjpe@100ms"] < hold["mpjpe@100ms"]
    assert ekf["mpjpe_unseen@100ms"] < 0.8 * hold["mpjpe_unseen@100ms"]


def test_finding_hold_last_beats_the_ekf_at_both_delays_with_the_protocols_phone(default_run):
    """The measured finding (the protocol's phone model: 3 cm white + 2 cm drifting error per axis): on this
    sequence the constant-velocity EKF does not beat hold-last, at 100 ms (0.0383 against 0.0333 m when
    measured) nor at 400 ms (0.128 against 0.066 m): velocity estimated from a noisy 30 fps stream makes
    extrapolating worse than holding. `bench sweep-sensors` maps the phone accuracy at which it starts to win."""
    _, _, scores = default_run
    ekf, hold = scores["ekf"], scores["hold-last"]
    assert hold["mpjpe@100ms"] < ekf["mpjpe@100ms"] < 1.3 * hold["mpjpe@100ms"]    # close, but behind
    assert ekf["mpjpe@400ms"] > 1.5 * hold["mpjpe@400ms"]                          # clearly behind


def test_both_delays_are_reported_and_400ms_is_harder(default_run):
    _, _, scores = default_run
    for method in ("hold-last", "ekf"):
        s = scores[method]
        assert set(s) == {f"{m}@{d}" for m in ("mpjpe", "mpjpe_abs", "mpjpe_unseen") for d in ("100ms", "400ms")}
        assert 0 < s["mpjpe@100ms"] < s["mpjpe@400ms"] < 1.0


def test_filter_converges_on_a_constant_velocity_track():
    """A joint moving at constant velocity with small noise: the velocity converges to the truth when the
    filter is told the motion is nearly unaccelerated (small accel_psd)."""
    rng = np.random.default_rng(0)
    dt, v = 1 / 30, np.array([0.5, -0.2, 0.1])
    f = ConstantVelocityFilter(1, dt, EKFConfig(accel_psd=0.01))
    for k in range(120):
        if k:
            f.predict()
        f.update(np.array([0]), (v * k * dt + rng.normal(0, 0.002, 3))[None], 0.002)
    np.testing.assert_allclose(f.x[0, :, 1], v, atol=0.02)


def test_nan_measurements_are_skipped():
    f = ConstantVelocityFilter(2, 1 / 30, EKFConfig())
    f.update(np.array([0, 1]), np.array([[0.0, 0, 0], [np.nan, 0, 0]]), 0.01)
    assert f.seen.tolist() == [True, False]
    assert np.isnan(f.positions()[1]).all()


def test_ekf_config_rejects_bad_values():
    from bench.core.errors import ConfigError

    with pytest.raises(ConfigError, match="accel_psd must be a positive number"):
        EKFConfig(accel_psd=-1.0)


def test_root_relative_mpjpe_ignores_a_global_offset(default_run):
    """Shifting a whole prediction leaves the root-relative MPJPE unchanged and moves the absolute one."""
    from bench.core.types import Prediction

    task, eps, _ = default_run
    ep = eps[0]
    pred = HoldLast().predict([ep])[0]
    shifted = Prediction(ep.id, joints3d=pred.joints3d + np.array([0.5, 0.0, 0.0]))
    a = {m.name: m.value for m in task.score([ep], [pred], 0)}
    b = {m.name: m.value for m in task.score([ep], [shifted], 0)}
    assert b["mpjpe@100ms"] == pytest.approx(a["mpjpe@100ms"], abs=1e-12)
    assert b["mpjpe_abs@100ms"] > a["mpjpe_abs@100ms"] + 0.3


def test_score_rejects_bad_predictions(default_run):
    from bench.core.errors import MethodError
    from bench.core.types import Prediction

    task, eps, _ = default_run
    ep = eps[0]
    with pytest.raises(MethodError, match="expected a prediction of shape"):
        task.score([ep], [Prediction(ep.id, joints3d=np.zeros((3, 17, 3)))], 0)
    bad = np.zeros_like(ep.joints3d)
    bad[100, 3] = np.nan
    with pytest.raises(MethodError, match="non-finite values .* first at frame 70, joint 3"):
        task.score([ep], [Prediction(ep.id, joints3d=bad)], 0)
    with pytest.raises(MethodError, match="no joints3d prediction"):
        task.score([ep], [], 0)


def test_recorded_streams_are_used_with_the_protocol_delay(aistpp_episodes):
    """A dataset that ships its own streams (D-LSAM's IOBT/TDPT at 60 Hz) keeps them, resampled to 30 fps."""
    from bench.core.types import Stream

    ep = aistpp_episodes[0]
    t = np.arange(ep.num_frames) / ep.fps
    up = Stream("upper", ep.joints3d[:, :13] + 0.001, t, tuple(range(13)))
    full = Stream("full", ep.joints3d + 0.002, t, tuple(range(17)))
    full.joints[5, 3] = np.nan  # a dropout survives resampling as interpolation from its neighbours
    prepared = FusionTask().prepare([replace(ep, streams=(up, full))], seed=0)
    assert [p.stream("full").delay for p in prepared] == [pytest.approx(0.1), pytest.approx(0.4)]
    np.testing.assert_allclose(prepared[0].stream("full").joints[10], ep.joints3d[20] + 0.002)
    np.testing.assert_allclose(prepared[0].stream("upper").joints, ep.joints3d[::2, :13] + 0.001)
    assert np.isfinite(prepared[0].stream("full").joints).all()


@pytest.mark.parametrize("method", ["ekf", "ekf-ca"])
def test_closed_form_propagation_equals_re_running_the_filter(default_run, method):
    """The Kalman filters' present pose comes from a closed-form map of the lagged state in steady state; it
    equals re-running the filter through the buffered frames (the reference) to 1e-9 m on whole episodes, also
    with dropouts in both streams (where the loop re-runs the filter itself), and the map is used."""
    from bench.methods.fusion_common import fusion_inputs
    from bench.methods.registry import methods

    _, eps, _ = default_run
    rng = np.random.default_rng(3)
    holed = []
    for ep in eps:
        up, full = ep.stream("upper"), ep.stream("full")
        uj, fj = up.joints.copy(), full.joints.copy()
        uj[rng.random(uj.shape[:2]) < 0.03] = np.nan            # 3 % of real-time joints dropped
        fj[rng.random(fj.shape[0]) < 0.05] = np.nan             # 5 % of full-body frames lost
        holed.append(replace(ep, id=ep.id + "-holed", streams=(replace(up, joints=uj), replace(full, joints=fj))))
    cls = methods.get(method)
    reference = cls()
    reference.reprocess = True
    for ep in [*eps, *holed]:
        ours, ref = cls().predict([ep])[0].joints3d, reference.predict([ep])[0].joints3d
        assert np.array_equal(np.isnan(ours), np.isnan(ref))
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9, equal_nan=True)
    loop = cls()._loop(fusion_inputs(eps[1]))
    for k in range(250):                                     # the covariance reaches its fixed point
        loop.step(k)
    loop.map_hits = loop.map_misses = 0
    for k in range(250, eps[1].num_frames):
        loop.step(k)
    assert loop.map_misses == 0 and loop.map_hits == eps[1].num_frames - 250, "steady state reuses the map"
