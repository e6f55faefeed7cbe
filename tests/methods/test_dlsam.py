"""D-LSAM (initial design, Method 4) and D-LSPF on toy-sized training: contract, causality, determinism, cache."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from bench.methods.dlsam.config import DLSAMConfig, DLSAMM4Config, DLSPFConfig
from bench.core.errors import ConfigError, MethodError

torch = pytest.importorskip("torch")

TOY = dict(latent=8, wae_encoder=(16,), wae_decoder=(32, 32), wae_steps=40, wae_batch=64, dim=16, heads=2,
           ts_steps=30, batch=16, stride=8)
TOY_ASSIM = dict(obs_widths=(16,), assim_steps=40)


def _methods():
    from bench.methods.dlsam.method import DLSAM, DLSAMM4, DLSPF

    return {
        "dlsam": lambda: DLSAM(DLSAMConfig(**TOY, **TOY_ASSIM), seed=0),
        "dlsam-m4": lambda: DLSAMM4(DLSAMM4Config(**TOY, **TOY_ASSIM), seed=0),
        "dlspf": lambda: DLSPF(DLSPFConfig(**TOY, particles=4), seed=0),
    }


@pytest.fixture(scope="module")
def episodes():
    from bench.sim.simulate import simulate_episodes
    from bench.tasks.fusion import FusionTask

    eps = simulate_episodes("dlsam", subjects=2, reps=1, seed=0, classes=("walking", "box step"))
    task = FusionTask()
    train = task.prepare([e for e in eps if "_s01_" in e.id], 0)
    test = task.prepare([e for e in eps if "_s02_" in e.id], 0)
    return train, test[:2]     # test: one sequence at 100 and 400 ms


@pytest.fixture(scope="module")
def fitted(episodes, bench_cache):
    train, _ = episodes
    out = {}
    for name, make in _methods().items():
        m = make()
        m.fit(train, "fusion")
        out[name] = m
    return out


def test_config_errors():
    with pytest.raises(ConfigError, match="latent must be an integer >= 1"):
        DLSAMConfig(latent=0)
    with pytest.raises(ConfigError, match="heads"):
        DLSAMConfig(latent=8, dim=30, heads=4)
    with pytest.raises(ConfigError, match="particles"):
        DLSPFConfig(particles=0)
    with pytest.raises(ConfigError, match="dropout"):
        DLSAMM4Config(dropout=1.0)
    full = DLSAMM4Config.full()
    assert (full.latent, full.dim, full.epochs, full.obs_widths) == (64, 256, 30, (512, 256))
    assert DLSPFConfig.full().particles == 100


def test_import_loads_no_torch():
    code = ("import sys, bench.methods.dlsam, bench.methods.dlsam.method, bench.methods.ekf_ca; "
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_pretraining_losses_decrease(fitted):
    for name, m in fitted.items():
        for stage, hist in m.history.items():
            if stage != "assim":
                assert np.mean(hist[-10:]) < np.mean(hist[:10]), (name, stage)


@pytest.mark.parametrize("name", ["dlsam-m4", pytest.param("dlsam", marks=pytest.mark.slow)])
def test_assimilation_lowers_its_loss_at_the_small_config(name, bench_cache):
    """The small default config (what the leaderboard cells train) on simulated D-LSAM-format training data: the
    assimilation stage's loss falls (mean of the last 10 batches below the first 10). The toy config above is too
    small for this: its 40-step WAE leaves the assimilation stage nothing to improve (its loss stays flat)."""
    from bench.methods.dlsam.method import DLSAM, DLSAMM4
    from bench.sim.simulate import simulate_episodes
    from bench.tasks.fusion import FusionTask

    eps = simulate_episodes("dlsam", subjects=1, reps=1, seed=0)
    m = {"dlsam": DLSAM, "dlsam-m4": DLSAMM4}[name](seed=0)
    m.fit(FusionTask().prepare(eps, 0), "fusion")
    hist = m.history["assim"]
    assert len(hist) == m.config.assim_steps and np.mean(hist[-10:]) < np.mean(hist[:10])


def test_predict_shapes_and_errors(fitted, episodes):
    _, test = episodes
    for name, m in fitted.items():
        preds = m.predict(test)
        assert [p.episode_id for p in preds] == [e.id for e in test]
        for ep, p in zip(test, preds):
            d = round(ep.stream("full").delay * ep.fps)
            assert p.joints3d.shape == ep.joints3d.shape
            assert np.isfinite(p.joints3d[d:]).all(), name
    with pytest.raises(MethodError, match="call fit"):
        _methods()["dlsam"]().predict(test)


@pytest.mark.parametrize("name", ["dlsam", "dlsam-m4", "dlspf"])
def test_causal(fitted, episodes, name):
    """Data arriving after frame k (upper after k, full after k - D) does not change the output up to k."""
    ep = episodes[1][1]                                            # the 400 ms episode
    up, full = ep.stream("upper"), ep.stream("full")
    d, k = round(full.delay * ep.fps), 50
    up2 = replace(up, joints=np.concatenate([up.joints[: k + 1], up.joints[k + 1 :] + 0.5]))
    full2 = replace(full, joints=np.concatenate([full.joints[: k - d + 1], full.joints[k - d + 1 :] - 0.5]))
    changed = replace(ep, streams=(up2, full2))
    a, b = (fitted[name].predict([e])[0].joints3d for e in (ep, changed))
    np.testing.assert_array_equal(a[: k + 1], b[: k + 1])
    assert not np.allclose(a[k + 1 :], b[k + 1 :])


def test_deterministic_and_cached(fitted, episodes, tmp_path, monkeypatch):
    train, test = episodes
    fresh = _methods()["dlsam-m4"]()
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path))              # an empty cache: trains again
    fresh.fit(train, "fusion")
    assert fresh.cache_hits == []
    np.testing.assert_array_equal(fresh.predict(test)[0].joints3d, fitted["dlsam-m4"].predict(test)[0].joints3d)
    again = _methods()["dlsam-m4"]()
    again.fit(train, "fusion")                                    # the same cache: loads every stage
    assert again.cache_hits == ["wae", "dlsam-m4"]
    np.testing.assert_array_equal(again.predict(test)[0].joints3d, fresh.predict(test)[0].joints3d)


def test_save_load_latency_complexity(fitted, episodes, tmp_path):
    from bench.methods.dlsam.method import DLSAM
    from bench.metrics.complexity import complexity

    _, test = episodes
    m = fitted["dlsam"]
    m.save(tmp_path / "dlsam.pt")
    loaded = DLSAM(seed=5)
    loaded.load(tmp_path / "dlsam.pt")
    assert loaded.config == m.config
    np.testing.assert_array_equal(loaded.predict(test)[0].joints3d, m.predict(test)[0].joints3d)
    for name in ("dlsam", "dlsam-m4"):
        step = fitted[name].latency_step(test[0])
        assert tuple(step().shape) == (1, test[0].skeleton.num_joints, 3)
        module, shape = fitted[name].torch_model()
        assert complexity(module, shape)["params"] > 0


def test_beats_mean_pose(fitted, episodes):
    """Learnability on a held-out subject: better than the training mean pose placed at the real-time root."""
    from bench.geometry.skeletons import root_relative

    train, test = episodes
    mean_pose = np.mean([root_relative(e.joints3d, e.skeleton).mean(0) for e in train], axis=0)   # (J, 3)
    ep = test[0]
    truth = root_relative(ep.joints3d, ep.skeleton)[30:]
    ref = np.linalg.norm(mean_pose - truth, axis=-1).mean()
    pred = root_relative(fitted["dlsam-m4"].predict([ep])[0].joints3d, ep.skeleton)[30:]
    assert np.linalg.norm(pred - truth, axis=-1).mean() < ref


def test_fine_tuning_starts_from_the_pretrained_weights(episodes, bench_cache, monkeypatch):
    """``pretrain`` then ``fit`` (paper 001 4.2): stages 1-2 continue from the pre-trained weights, cached under
    keys of their own; a second run loads every stage and predicts the same."""
    from bench.methods.dlsam import training
    from bench.methods.dlsam.method import DLSAM

    seen: list[tuple[str, object]] = []
    for stage, fn in (("wae", training.train_wae), ("ts", training.train_time_stepping)):
        def spy(*a, init=None, _fn=fn, _stage=stage, **k):
            seen.append((_stage, init))
            return _fn(*a, init=init, **k)
        monkeypatch.setattr(training, f"train_{'wae' if stage == 'wae' else 'time_stepping'}", spy)
    train, test = episodes
    m = DLSAM(DLSAMConfig(**TOY, **TOY_ASSIM), seed=0)
    m.pretrain(train, "fusion")
    pre = {k: {n: t.clone() for n, t in v.items()} for k, v in m._pretrained["states"].items()}
    m.fit(train, "fusion")
    assert [s for s, _ in seen] == ["wae", "ts", "wae", "ts"] and seen[0][1] is None and seen[1][1] is None
    for (stage, init) in seen[2:]:                                          # fine-tuning got the pre-trained weights
        assert set(init) == set(pre[stage]) and all(torch.equal(init[n], pre[stage][n]) for n in init)
    assert len(m.history["pretrain_wae"]) == len(m.history["wae"])
    (pred,) = m.predict(test[:1])
    assert pred.joints3d.shape == test[0].joints3d.shape and np.isfinite(pred.joints3d[30:]).all()
    again = DLSAM(DLSAMConfig(**TOY, **TOY_ASSIM), seed=0)
    again.pretrain(train, "fusion")
    again.fit(train, "fusion")
    assert again.cache_hits == ["wae", "ts", "wae", "ts", "dlsam"] and len(seen) == 4
    np.testing.assert_array_equal(again.predict(test[:1])[0].joints3d, pred.joints3d)


def test_fine_tuning_refuses_another_skeleton(episodes, bench_cache):
    from bench.methods.dlsam.method import DLSAMM4
    from bench.datasets.registry import datasets
    from bench.tasks.fusion import FusionTask

    train, _ = episodes
    m = DLSAMM4(DLSAMM4Config(**TOY, **TOY_ASSIM), seed=0)
    m.pretrain(train, "fusion")
    other = FusionTask().prepare(datasets.get("aistpp")().episodes(), 0)    # COCO-17, not retargeted
    with pytest.raises(MethodError, match="pre-trained on 18 joints"):
        m.fit(other, "fusion")


def test_keep_variant_shares_method_4s_network_and_passes_the_headset_through(fitted, episodes, bench_cache):
    """dlsam-m4-keep trains nothing of its own (every stage comes from dlsam-m4's cache) and differs from it only
    on the joints the real-time stream measures, which it outputs as measured."""
    from bench.methods.dlsam.method import DLSAMM4Keep

    train, test = episodes
    keep, m4 = DLSAMM4Keep(DLSAMM4Config(**TOY, **TOY_ASSIM), seed=0), _methods()["dlsam-m4"]()
    for m in (keep, m4):
        m.fit(train, "fusion")
        assert m.cache_hits == ["wae", "dlsam-m4"]
    for ep, a, b in zip(test, keep.predict(test), m4.predict(test)):
        up = ep.stream("upper")
        seen = list(up.joint_index)
        unseen = [j for j in range(ep.skeleton.num_joints) if j not in seen]
        np.testing.assert_array_equal(a.joints3d[:, seen], up.joints)
        np.testing.assert_array_equal(a.joints3d[:, unseen], b.joints3d[:, unseen])
        assert not np.allclose(a.joints3d[30:, seen], b.joints3d[30:, seen])
