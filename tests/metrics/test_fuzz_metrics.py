"""Hostile inputs for the metric functions: random shapes, NaN, inf and empty arrays.

Every call must either return a finite number (or NaN where the docstring says a value is undefined) or raise
MetricError with a message; never another exception, and never a silent inf.
"""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bench.core.errors import MetricError
from bench.metrics import angles, classification, pck, pose3d

_values = st.one_of(st.floats(-1e3, 1e3), st.just(np.nan), st.just(np.inf), st.just(-np.inf))


def _shape3(draw):
    return tuple(draw(st.lists(st.integers(0, 4), min_size=1, max_size=4)))


@st.composite
def pose_pairs(draw):
    shape = _shape3(draw)
    other = shape if draw(st.booleans()) else _shape3(draw)
    return (draw(arrays(np.float64, shape, elements=_values)), draw(arrays(np.float64, other, elements=_values)))


def _call(fn, *args, **kw):
    try:
        out = fn(*args, **kw)
    except MetricError as exc:
        assert str(exc)
        return None
    return out


_settings = settings(max_examples=150, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_settings
@given(pose_pairs())
def test_pose3d_metrics_never_crash(pair):
    pred, target = pair
    for fn in (pose3d.mpjpe, pose3d.pa_mpjpe, pose3d.n_mpjpe, pose3d.mpjve):
        out = _call(fn, pred, target)
        if out is not None:
            assert np.isfinite(out) or np.isnan(out)
            assert not np.isinf(out)


@st.composite
def pck_inputs(draw):
    n, j = draw(st.integers(0, 3)), draw(st.integers(0, 17))
    jp = j if draw(st.booleans()) else draw(st.integers(0, 17))
    pred = draw(arrays(np.float64, (n, jp, 2), elements=_values))
    target = draw(arrays(np.float64, (n, j, 2), elements=st.floats(0, 500)))
    visible = draw(arrays(np.int64, (n, j), elements=st.integers(0, 1)))
    norm = draw(arrays(np.float64, (draw(st.integers(0, 3)),), elements=_values))
    return pred, target, visible, norm


@_settings
@given(pck_inputs())
def test_pck_metrics_never_crash(inputs):
    pred, target, visible, norm = inputs
    for fn in (pck.pck_mean, pck.pckh_mean):
        out = _call(fn, pred, target, visible, norm)
        if out is not None:
            assert not np.isinf(out)


@_settings
@given(st.integers(0, 5), st.integers(0, 5), st.integers(0, 3), st.booleans())
def test_angle_metrics_never_crash(t, a, seed, with_nan):
    rng = np.random.default_rng(seed)
    pred, target = rng.uniform(0, 180, (t, a)), rng.uniform(0, 180, (t, max(a - (seed == 1), 0)))
    if with_nan and pred.size:
        pred.flat[0] = np.nan
    conf = rng.uniform(0, 1, (t, a))
    for out in (_call(angles.mean_angle_rmse, pred, target), _call(angles.mean_angle_rmse_at, pred, target, conf)):
        if out is not None:
            assert not np.isinf(out)


@_settings
@given(st.lists(st.one_of(st.integers(0, 3), st.none(), st.floats(allow_nan=True)), max_size=8),
       st.lists(st.integers(0, 3), max_size=8))
def test_classification_metrics_never_crash(pred, target):
    for fn in (classification.accuracy, classification.macro_f1, classification.mean_class_accuracy):
        out = _call(fn, pred, target)
        if out is not None:
            assert 0.0 <= out <= 1.0
