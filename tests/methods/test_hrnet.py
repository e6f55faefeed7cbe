"""MC-HRNet-AM (paper 000, 2.1) and the HRNet-W32 reference: sizes, heatmap coding, training and the cache."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("cv2")

from bench.methods.hrnet import HRNetW32Config, HRNetW32Method, MCHRNetAMConfig, MCHRNetAMMethod  # noqa: E402
from bench.methods.hrnet import heatmaps as hm  # noqa: E402
from bench.core.errors import ConfigError, MethodError  # noqa: E402

# paper 000, Table 1 at 256x192
PAPER = {"hrnet-w32": (28.52e6, 15.30e9), "mc-hrnet-am": (1.54e6, 0.64e9)}
TINY = dict(input_height=64, input_width=48, sigma=1.5, steps=12, batch_size=8, max_train_crops=48)


def _bgr(ep):
    frames = ep.frames()      # the renderer gives RGB; Episode.frames promises BGR (as the dance adapter)
    return dataclasses.replace(ep, frames=lambda f=frames: np.ascontiguousarray(f[..., ::-1]))


@pytest.fixture(scope="module")
def dance():
    """Two rendered fast 'jump' takes: subject s01 to train, s02 to test (about 100 frames, 2 persons each)."""
    from bench.sim.simulate import rendered_episode, simulate_episodes

    eps = simulate_episodes("dance", subjects=2, reps=1, seed=0, tempo="fast", classes=("jump",))
    r = [_bgr(rendered_episode(e, seed=0)) for e in eps]
    return [e for e in r if e.subject == "s01"], [e for e in r if e.subject == "s02"]


def test_complexity_at_256x192_against_table_1():
    from bench.metrics.complexity import count_flops, count_params

    from bench.methods.hrnet.train import torch_context

    measured = {}
    for M in (HRNetW32Method, MCHRNetAMMethod):
        net, shape = M(M.Config.full()).torch_model()
        assert shape == (1, 3, 256, 192)
        out = []
        hook = net.head.register_forward_hook(lambda mod, inp, y: out.append(tuple(y.shape)))
        with torch_context(1):          # one thread: two threads on two busy cores ran this 3-8x slower
            measured[M.name] = (count_params(net), count_flops(net, shape))
        hook.remove()
        assert out == [(1, 17, 64, 48)]
    for name, (p, f) in measured.items():
        print(f"{name}: {p / 1e6:.2f} M params (paper {PAPER[name][0] / 1e6:.2f}), {f / 1e9:.2f} GFLOPs = 2 x MACs "
              f"({f / 2e9:.2f} GMACs; paper {PAPER[name][1] / 1e9:.2f} 'GFLOPs')")
    (p_h, f_h), (p_m, f_m) = measured["hrnet-w32"], measured["mc-hrnet-am"]
    print(f"MC-HRNet-AM / HRNet-W32: params {p_m / p_h:.1%}, FLOPs {f_m / f_h:.1%} (paper: 6.3%; 5.37% / 4.25%)")
    # the standard HRNet-W32: 28.5 M parameters (Sun et al. 2019)
    assert abs(p_h / 28.5e6 - 1) < 0.02
    # the paper's 15.30 "GFLOPs" are FLOPs = 2 x MACs (7.6 GMACs), not MACs
    assert abs(f_h / PAPER["hrnet-w32"][1] - 1) < 0.02
    assert p_m / p_h < 0.1 and f_m / f_h < 0.1


def test_heatmap_round_trip_is_sub_pixel():
    rng = np.random.default_rng(0)
    pts = np.stack([rng.uniform(4, 43, (64, 17)), rng.uniform(4, 59, (64, 17))], axis=-1)   # (64, 17, 2)
    maps, weight = hm.encode(pts, np.ones((64, 17)), (64, 48), sigma=2.0)
    assert maps.shape == (64, 17, 64, 48) and weight.all()
    coords, peak = hm.decode(maps, blur=hm.dark_kernel(2.0))
    assert np.abs(coords - pts).max() < 0.1                      # integer argmax alone is up to 0.5 off
    coarse, _ = hm.decode(maps, dark=False)
    assert np.abs(coords - pts).mean() < 0.2 * np.abs(coarse - pts).mean()
    # image → heatmap → image through the crop affine, with rotation
    c, s = hm.box_center_size(np.array([40.0, 30.0, 60.0, 120.0]), 0.75, 1.25)
    A = hm.crop_affine(c, s, (192, 256), 20.0, stride=4)
    img_pts = rng.uniform([50, 60], [90, 140], (1, 17, 2))
    maps, _ = hm.encode(hm.apply_affine(A, img_pts), np.ones((1, 17)), (64, 48), sigma=2.0)
    back = hm.apply_affine(hm.invert_affine(A), hm.decode(maps, blur=11)[0])
    assert np.abs(back - img_pts).max() < 0.1 * 4 * s[0] / 192  # 0.1 heatmap px in image pixels


def test_unlabelled_joints_have_zero_weight():
    pts = np.array([[[5.0, 5.0], [np.nan, np.nan], [200.0, 5.0], [6.0, 6.0]]])
    maps, w = hm.encode(pts, np.array([[2, 2, 2, 0]]), (16, 12), sigma=1.0)
    assert w.tolist() == [[1, 0, 0, 0]] and not maps[0, 1:].any()


def test_config_errors():
    with pytest.raises(ConfigError, match="multiple of 16"):
        MCHRNetAMConfig(input_height=100)
    with pytest.raises(ConfigError, match="width must be even|stem and width"):
        MCHRNetAMConfig(width=15)
    with pytest.raises(ConfigError, match="modules must be three"):
        HRNetW32Config(modules=(1, 1))
    with pytest.raises(ConfigError, match="scale_aug"):
        HRNetW32Config(scale_aug=1.5)
    with pytest.raises(ConfigError, match="keypoints2d"):
        MCHRNetAMMethod().fit([], "action")
    with pytest.raises(MethodError, match="before fit"):
        MCHRNetAMMethod().predict([])


def test_training_lowers_loss_and_predicts_every_box(dance, tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path))
    train, test = dance
    m = MCHRNetAMMethod(MCHRNetAMConfig(**{**TINY, "steps": 40}), seed=0)
    m.fit(train, "keypoints2d")
    losses = np.array(m.losses)
    assert len(losses) == 40 and losses[-10:].mean() < losses[:5].mean()
    (pred,) = m.predict(test[:1])
    T, P = test[0].boxes.shape[:2]
    assert pred.joints2d.shape == (T, P, 17, 3) and pred.scores.shape == (T, P)
    has_box = np.isfinite(test[0].boxes).all(-1)
    assert np.isfinite(pred.joints2d[has_box]).all() and np.isnan(pred.joints2d[~has_box]).all()
    step = m.latency_step(test[0])
    assert step().shape == (1, 17, 16, 12)


@pytest.mark.parametrize("M", [MCHRNetAMMethod, HRNetW32Method])
def test_deterministic_and_cached(M, dance, tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path))
    train, test = dance
    short = dataclasses.replace(test[0], boxes=test[0].boxes[:6], joints2d=test[0].joints2d[:6])
    a = M(M.Config(**TINY), seed=3)
    a.use_cache = False
    a.fit(train, "keypoints2d")
    b = M(M.Config(**TINY), seed=3)
    b.fit(train, "keypoints2d")                       # trains and writes the checkpoint
    assert not b.loaded_from_cache and len(list((tmp_path / "checkpoints").glob(f"{M.name}-*.pt"))) == 1
    c = M(M.Config(**TINY), seed=3)
    c.fit(train, "keypoints2d")
    assert c.loaded_from_cache
    pa, pb, pc = (x.predict([short])[0].joints2d for x in (a, b, c))
    np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(pb, pc)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured: 300 CPU steps from scratch give PCK@0.1 0.45 against the "
                   "mean pose's 0.60 on this split; the small config does not learn enough to beat it")
def test_beats_mean_pose_in_box(dance, tmp_path, monkeypatch):
    """The small default config, trained on one subject, against the training mean pose placed in each box."""
    from bench.metrics.pck import bbox_size, pck

    monkeypatch.setenv("BENCH_CACHE", str(tmp_path))
    train, test = dance
    m = MCHRNetAMMethod(seed=0)
    m.fit(train, "keypoints2d")
    (pred,) = m.predict(test)
    gt, box = test[0].joints2d[:, 0], test[0].boxes[:, 0]                  # the dancer (person 0)
    tr_gt = np.concatenate([e.joints2d[:, 0] for e in train])
    tr_box = np.concatenate([e.boxes[:, 0] for e in train])
    rel = np.nanmean((tr_gt[..., :2] - tr_box[:, None, :2]) / tr_box[:, None, 2:], axis=0)   # (17, 2)
    ref = box[:, None, :2] + rel[None] * box[:, None, 2:]
    vis, norm = gt[..., 2] > 0, bbox_size(box)
    ours = pck(pred.joints2d[:, 0, :, :2], gt[..., :2], vis, norm, thr=0.1).mean
    base = pck(ref, gt[..., :2], vis, norm, thr=0.1).mean
    print(f"PCK@0.1 (bbox): mc-hrnet-am {ours:.3f}, mean pose in box {base:.3f}")
    assert ours > base
