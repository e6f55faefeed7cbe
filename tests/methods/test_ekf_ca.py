"""ekf-ca: the constant-acceleration fusion filter."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bench.methods.ekf_ca import EKFCA, ConstantAccelerationFilter, EKFCAConfig
from bench.core.errors import ConfigError
from bench.geometry.skeletons import COCO17
from bench.core.types import Episode, Stream


def _episode(traj: np.ndarray, delay_frames: int, fps: float = 30.0) -> Episode:
    """All joints follow ``traj (T, 3)``; the real-time stream sees joints 0..4, noise-free."""
    t = len(traj)
    joints = np.repeat(traj[:, None], COCO17.num_joints, axis=1)
    ts = np.arange(t) / fps
    upper = Stream("upper", joints[:, :5].copy(), ts, tuple(range(5)), 0.0, 0.001)
    full = Stream("full", joints.copy(), ts, tuple(range(COCO17.num_joints)), delay_frames / fps, 0.001)
    return Episode("toy", "toy", "", fps, COCO17, joints3d=joints, streams=(upper, full))


def test_config_errors():
    with pytest.raises(ConfigError, match="jerk_psd must be a positive number"):
        EKFCAConfig(jerk_psd=0)
    with pytest.raises(ConfigError, match="init_acc_std"):
        EKFCAConfig(init_acc_std=float("nan"))


def test_constant_acceleration_is_extrapolated_exactly():
    """Uniform acceleration: CA tracks the unseen joints through a 12-frame delay; CV lags behind."""
    from bench.methods.ekf import EKF

    t = np.arange(120) / 30.0
    traj = np.stack([0.5 * 2.0 * t**2, np.zeros_like(t), np.zeros_like(t)], axis=1)   # a = 2 m/s² along x
    ep = _episode(traj, delay_frames=12)
    ca = EKFCA().predict([ep])[0].joints3d
    cv = EKF().predict([ep])[0].joints3d
    err = lambda p: np.abs(p[60:, 5:] - ep.joints3d[60:, 5:]).max()   # noqa: E731 - unseen joints, settled
    assert err(ca) < 0.01
    assert err(ca) < err(cv)


def test_shapes_causal_and_latency():
    rng = np.random.default_rng(0)
    ep = _episode(np.cumsum(rng.normal(0, 0.01, (90, 3)), axis=0), delay_frames=3)
    m = EKFCA()
    a = m.predict([ep])[0].joints3d
    assert a.shape == ep.joints3d.shape and np.isfinite(a[3:]).all()
    k = 40
    up, full = ep.streams
    changed = replace(ep, streams=(replace(up, joints=np.concatenate([up.joints[: k + 1], up.joints[k + 1 :] + 1])),
                                   replace(full, joints=np.concatenate([full.joints[: k - 2], full.joints[k - 2 :] + 1]))))
    b = m.predict([changed])[0].joints3d
    np.testing.assert_array_equal(a[: k + 1], b[: k + 1])
    m.latency_step(ep)()


def test_filter_copy_is_independent():
    f = ConstantAccelerationFilter(2, 1 / 30, EKFCAConfig())
    f.update(np.arange(2), np.zeros((2, 3)), 0.01)
    g = f.copy()
    g.predict()
    g.update(np.arange(2), np.ones((2, 3)), 0.01)
    assert np.all(f.positions() == 0)
