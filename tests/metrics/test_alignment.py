"""Time alignment by cross-correlating variation functions (paper 002, section 3.1)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.core.errors import MetricError
from bench.metrics.alignment import (
    align_offset,
    feature_variation,
    resample_nearest,
    trajectory_variation,
)


def _sit_stand(T: int, fps: float, rng: np.random.Generator) -> np.ndarray:
    """A pelvis trajectory (T, 3) metres as in Fig. 3: seated for 6 s, then sit-to-stand cycles of irregular length."""
    t = np.arange(T) / fps
    cycle = np.cumsum(rng.uniform(0.5, 1.5, T)) / fps * (2 * np.pi / 7.0)   # ~7 s cycles, tempo varying
    phase = np.where(t < 6.0, 0.0, cycle - cycle[int(6.0 * fps)])
    height = 0.45 + 0.25 * (1 - np.cos(phase)) / 2                        # seated 0.45 m, standing 0.70 m
    return np.stack([0.02 * np.sin(0.3 * t), height, 0.1 + 0.05 * (1 - np.cos(phase)) / 2], axis=1)


def test_variation_functions_are_eqs_1_and_2():
    b = np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
    np.testing.assert_allclose(trajectory_variation(b), [1.0, 3.0])
    np.testing.assert_allclose(feature_variation(np.array([[1.0, 0.0], [4.0, 4.0]])), [0.0, 25.0])


@pytest.mark.parametrize("delay", [0, 13, -9])
def test_recovers_a_known_offset_exactly(delay):
    rng = np.random.default_rng(0)
    fps = 10.0
    x = trajectory_variation(_sit_stand(300, fps, rng))                   # MoCap side
    y = np.roll(x, delay)                                                 # y[t + delay] = x[t]
    res = align_offset(x[20:280], y[20:280], fps=fps, max_lag=40)
    assert res.offset_frames == delay
    assert res.offset_seconds == pytest.approx(delay / fps)
    assert res.correlation == pytest.approx(1.0)


def test_recovers_the_offset_between_a_noisy_image_side_and_the_trajectories():
    """The image side starts 2.3 s later (the subject still seated), runs at a jittery rate, measures in other
    units and is noisy."""
    rng = np.random.default_rng(1)
    fps, T = 10.0, 400
    pelvis = _sit_stand(T, fps, rng)
    x = trajectory_variation(pelvis)                                      # trajectories at a constant 10 fps
    # Kinect: frames at jittered times starting 2.3 s after the MoCap, its "HOG" a nonlinear image of the pose
    times = 2.3 + np.cumsum(rng.uniform(0.05, 0.15, 300))
    times = times[times < (T - 1) / fps]
    idx = np.round(times * fps).astype(int)
    feats = np.stack([np.tanh(3 * pelvis[idx, 1]), pelvis[idx, 2] ** 2, np.sin(pelvis[idx, 1])], axis=1) * 50
    feats += rng.normal(scale=0.6, size=feats.shape)
    _, resampled = resample_nearest(times - times[0], feats, fps)      # the paper's 10 fps resampling
    y = feature_variation(resampled)
    # y[k] is the image at time times[0] + k / fps, i.e. x[k + times[0] * fps]: y lags x by -times[0] * fps
    res = align_offset(x, y, fps=fps)
    assert abs(res.offset_frames - (-times[0] * fps)) <= 1
    assert res.correlation > 0.8


def test_resample_nearest_and_errors():
    grid, v = resample_nearest(np.array([0.0, 0.26, 0.5]), np.array([[1.0], [2.0], [3.0]]), 4.0)
    np.testing.assert_allclose(grid, [0.0, 0.25, 0.5])
    np.testing.assert_allclose(v[:, 0], [1.0, 2.0, 3.0])
    with pytest.raises(MetricError, match="non-decreasing"):
        resample_nearest(np.array([0.0, -1.0]), np.zeros(2), 10.0)
    with pytest.raises(MetricError, match="1-D variation functions"):
        align_offset(np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(MetricError, match="no delay gave a defined correlation"):
        align_offset(np.ones(10), np.ones(10))
    with pytest.raises(MetricError, match="max_lag must be"):
        align_offset(np.arange(10.0), np.arange(10.0), max_lag=-1)
