"""detr-cmac: CMAC learns a curve, toy DETR training lowers the loss, determinism, cache, shapes, config errors."""

from __future__ import annotations

import numpy as np
import pytest

from bench.methods.detr_cmac import DETRCMAC, DETRCMACConfig
from bench.methods.detr_cmac.cmac import CMAC, CurveCMAC
from bench.core.errors import ConfigError, MethodError
from bench.geometry.skeletons import LAYOUTS
from bench.core.types import Episode

J = 17
TINY = DETRCMACConfig(image_size=(64, 48), channels=8, stacks=2, depth=1, d_model=16, heads=2, ffn=32,
                      dec_layers=1, queries=4, points=1, steps=30, batch_size=2, lr=1e-3, frames_per_video=4,
                      fusion_channels=8, fusion_blocks=1, fusion_steps=5, score_threshold=0.0, cmac_epochs=3)


def _toy(eid: str, T: int = 6) -> Episode:
    """Two persons drawn as bright joint dots on a dark 128 x 96 image, drifting right."""
    rng = np.random.default_rng(len(eid))
    shape = rng.uniform(-12, 12, size=(2, J, 2))
    centre = np.array([[35.0, 50.0], [90.0, 45.0]])
    j = shape[None] + centre[None, :, None] + np.arange(T)[:, None, None, None] * np.array([1.0, 0.0])
    joints = np.concatenate([j, np.full((T, 2, J, 1), 2.0)], -1)

    def frames():
        img = np.zeros((T, 96, 128, 3), np.uint8)
        for t in range(T):
            for p in range(2):
                for x, y in j[t, p].astype(int):
                    img[t, max(y - 1, 0):y + 2, max(x - 1, 0):x + 2] = (255, 200 - 150 * p, 80)
        return img

    return Episode(id=eid, dataset="toy", subject="s", fps=30.0, skeleton=LAYOUTS["coco17"], joints2d=joints,
                   track_ids=np.tile([0, 1], (T, 1)), frames=frames,
                   meta={"frame_moves": np.array(["jump"] * (T // 2) + ["spin"] * (T - T // 2), dtype=object)})


def test_cmac_learns_a_sine():
    x = np.linspace(0, 2 * np.pi, 200)[:, None]
    y = np.sin(x)
    net = CMAC(1, 1, quantum=0.05, tilings=8, memory=2048, beta=0.5, seed=0)
    errors = []
    rng = np.random.default_rng(0)
    for _ in range(15):
        order = rng.permutation(len(x))
        net.update(x[order], y[order])
        errors.append(float(np.sqrt(np.mean((net(x) - y) ** 2))))
    assert errors[-1] < 0.5 * errors[0] and errors[-1] < 0.05
    # the curve tracker follows a tracked curve and gives every frame of the span a value (gaps included)
    t = np.arange(100.0)
    clean = np.stack([np.sin(t / 8), np.cos(t / 8)], 1)
    seen = clean.copy()
    seen[40:44] = np.nan
    fit = CurveCMAC().smooth(t, seen, t)
    obs = np.isfinite(seen).all(1)
    assert np.sqrt(np.mean((fit[obs] - clean[obs]) ** 2)) < 0.1
    assert np.isfinite(fit).all()


def test_toy_training_lowers_the_loss_and_predicts_tracks(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path))
    train = [_toy("a"), _toy("bb")]
    m = DETRCMAC(TINY, seed=0)
    m.fit(train, "tracking")
    assert len(m.losses) == TINY.steps
    assert np.mean(m.losses[-5:]) < np.mean(m.losses[:5])
    test = [_toy("ccc", T=5)]
    (p,) = m.predict(test)
    assert p.joints2d.shape[0] == 5 and p.joints2d.shape[2:] == (J, 3) and p.track_ids.shape == p.joints2d.shape[:2]
    from bench.tasks.tracking import TrackingProtocol, TrackingTask

    TrackingTask(TrackingProtocol(bootstrap_resamples=10)).score(test, [p], seed=0)   # scores without errors
    # determinism: a second fit (no cache) gives identical predictions
    m2 = DETRCMAC(TINY, seed=0)
    m2.use_cache = False
    m2.fit(train, "tracking")
    assert m2.losses == m.losses
    np.testing.assert_array_equal(np.nan_to_num(m2.predict(test)[0].joints2d, nan=-1), np.nan_to_num(p.joints2d, nan=-1))
    # checkpoint reuse
    m3 = DETRCMAC(TINY, seed=0)
    m3.fit(train, "tracking")
    assert m3.loaded_from_cache
    np.testing.assert_array_equal(np.nan_to_num(m3.predict(test)[0].joints2d, nan=-1), np.nan_to_num(p.joints2d, nan=-1))
    module, shape = m3.torch_model()
    assert shape == (1, 3, 48, 64)


def test_config_and_use_errors():
    with pytest.raises(ConfigError, match="image_size"):
        DETRCMACConfig(image_size=(100, 50))
    with pytest.raises(ConfigError, match="d_model"):
        DETRCMACConfig(d_model=30, heads=4)
    with pytest.raises(ConfigError, match="score_threshold"):
        DETRCMACConfig(score_threshold=1.5)
    assert DETRCMACConfig.full().d_model == 256 and DETRCMACConfig.full(queries=100).queries == 100
    with pytest.raises(MethodError, match="before fit"):
        DETRCMAC(TINY).predict([_toy("x")])
    with pytest.raises(MethodError, match="training videos"):
        DETRCMAC(TINY).fit([], "tracking")
    with pytest.raises(ConfigError, match="supports task 'tracking'"):
        DETRCMAC(TINY).fit([_toy("x")], "fusion")


def test_import_does_not_import_torch():
    import subprocess
    import sys

    code = "import sys, bench.methods.detr_cmac, bench.methods.pose_tracker; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.slow
@pytest.mark.xfail(reason="measured: the small config (120 CPU steps) detects no person above score 0.5 on "
                          "dance-sim, so it only ties the empty-prediction reference", strict=True)
def test_learnability_on_dance_sim():
    from bench.datasets.registry import datasets
    from bench.tasks.tracking import TrackingTask
    from bench.core.types import Prediction

    (train, test), = datasets.get("dance-sim")().folds("random-80-20")
    m = DETRCMAC(seed=0)
    m.fit(train, "tracking")
    preds = m.predict(test)
    empty = [Prediction(e.id, joints2d=np.full((e.num_frames, 1, J, 3), np.nan),
                        track_ids=np.full((e.num_frames, 1), -1)) for e in test]
    task = TrackingTask()
    ours = {v.name: v.value for v in task.score(test, preds, seed=0)}
    ref = {v.name: v.value for v in task.score(test, empty, seed=0)}
    assert ours["idf1"] > ref["idf1"] and ours["mota_joint"] > ref["mota_joint"]
