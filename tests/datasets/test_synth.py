"""The simulator writes each dataset in its own format and the real adapter reads it back."""

import hashlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from bench.sim.simulate import simulate_episodes
from bench.sim.synth import POSITION_DECIMALS, synth, world_to_sensor
from bench.core.errors import ConfigError
from bench.datasets.registry import datasets


def _tree_hash(root):
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode() + p.read_bytes())
    return h.hexdigest()


def test_kard_round_trip_through_the_real_adapter(tmp_path):
    root = synth("kard", tmp_path / "k", subjects=2, reps=1, seed=3)
    ds = datasets.get("kard")(root)
    eps = {e.id: e for e in ds.episodes()}
    assert ds.synthetic and len(eps) == 36
    sim = {e.id: e for e in simulate_episodes("kard", subjects=2, reps=1, seed=3)}
    ep, src = eps["a05_s02_e01"], sim["a05_s02_e01"]
    assert ep.labels["action"] == src.labels["action"] == "High throw"
    truth = world_to_sensor(src.joints3d_true, src.camera)
    # sidecar: the truth on the simulator's canonical grid (10 µm), exactly as rounded
    np.testing.assert_array_equal(ep.joints3d_true, np.round(truth, POSITION_DECIMALS) + 0.0)
    ok = np.isfinite(src.joints3d).all(axis=-1)
    np.testing.assert_allclose(ep.joints3d[ok], world_to_sensor(src.joints3d, src.camera)[ok],
                               atol=1e-5)                                       # files: the 10 µm grid
    assert ep.angles.shape == (ep.num_frames, 4)
    assert _tree_hash(root) == _tree_hash(synth("kard", tmp_path / "k2", subjects=2, reps=1, seed=3))


@pytest.mark.parametrize("name, adapter, n", [("cad60", "cad60", 2 * 2), ("dlsam", "dlsam", 2), ("aistpp", "aistpp", 2)])
def test_formats_round_trip(tmp_path, name, adapter, n):
    classes = {"cad60": ("brushing teeth", "cooking (stirring)"), "dlsam": ("walking", "jumping jacks"),
               "aistpp": ("jump", "box step")}[name]
    from bench.sim.motions import CLASSES

    classes = tuple(c for c in classes if c in CLASSES[name if name != "aistpp" else "dance"]) or None
    root = synth(name, tmp_path / name, subjects=2, reps=1, seed=0, classes=classes)
    ds = datasets.get(adapter)(root)
    eps = ds.episodes()
    assert ds.synthetic and len(eps) >= len(classes or ()) and all(e.num_frames > 30 for e in eps)
    if name == "dlsam":
        assert {s.name for s in eps[0].streams} == {"upper", "full"}
        assert [len(x) for x in ds.split("dlsam-1-2")] == [len(eps) // 2, len(eps) - len(eps) // 2]


def test_gestures_and_dance_round_trip_with_video(tmp_path):
    g = datasets.get("gestures")(synth("gestures", tmp_path / "g", subjects=1, reps=1, seed=0, classes=("Help",)))
    (ep,) = g.episodes()
    assert ep.labels["action"] == "Help" and ep.angles is not None and ep.frames is not None
    frames = np.stack(list(ep.frames()))
    assert frames.shape[0] == ep.num_frames and frames.shape[1:] == (240, 320, 3)
    d = datasets.get("dance")(synth("dance", tmp_path / "d", subjects=1, reps=1, seed=0, classes=("spin",)))
    eps = d.episodes()
    assert sorted(e.labels["tempo"] for e in eps) == ["fast", "slow"]
    assert eps[0].joints2d.shape[2:] == (17, 3) and (eps[0].track_ids >= 0).any()


def test_kard_format_classes_are_learnable_but_not_trivial(tmp_path):
    """Nearest centroid on raw joints (resampled to 20 frames), read back through the KARD adapter."""
    ds = datasets.get("kard")(synth("kard", tmp_path / "k", subjects=6, reps=2, seed=0))
    eps = ds.episodes()
    classes = sorted({e.labels["action"] for e in eps})

    def feat(e):
        idx = np.linspace(0, e.num_frames - 1, 20).round().astype(int)
        return e.joints3d[idx].ravel()

    train = [e for e in eps if e.subject in ("s01", "s02", "s03", "s04")]
    test = [e for e in eps if e.subject in ("s05", "s06")]
    cent = np.stack([np.mean([feat(e) for e in train if e.labels["action"] == c], axis=0) for c in classes])
    pred = [classes[int(np.argmin(((cent - feat(e)) ** 2).sum(1)))] for e in test]
    acc = np.mean([p == e.labels["action"] for p, e in zip(pred, test)])
    print(f"nearest-centroid accuracy on KARD-format simulated data: {acc:.3f} (chance {1 / len(classes):.3f})")
    assert 3 / len(classes) < acc < 0.95


def test_synth_refuses_a_non_empty_folder_and_unknown_names(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "f").write_text("keep me")
    with pytest.raises(ConfigError, match="not empty"):
        synth("kard", tmp_path / "x", subjects=1, reps=1, seed=0)
    assert (tmp_path / "x" / "f").read_text() == "keep me"
    with pytest.raises(ConfigError, match="no simulator for 'nope'"):
        synth("nope", tmp_path / "y", subjects=1, reps=1, seed=0)


@pytest.mark.parametrize("name, classes", [("kard", ("High throw",)), ("cad60", ("brushing teeth",)),
                                           ("service", ("Hello",))])
def test_truth_sidecar_is_in_the_frame_of_the_files(tmp_path, name, classes):
    """The clean truth must be the files' skeleton without the sensor noise: same frame, a few cm apart."""
    eps = datasets.get(name)(synth(name, tmp_path / name, subjects=1, reps=1, seed=0, classes=classes)).episodes()
    assert eps
    for ep in eps:
        gap = np.nanmean(np.linalg.norm(ep.joints3d_true - ep.joints3d, axis=-1))
        assert gap < 0.15, f"{ep.id}: truth {gap:.2f} m away from the written skeleton"


def test_two_processes_generating_one_set_on_a_cold_cache_both_get_it(tmp_path):
    """Grid workers asking for the same simulated set at once: one generates, the other waits and reads it; a
    killed generator's temporary folder is cleared."""
    from bench.sim.synth import SIM_DATASETS, synth_version

    base = tmp_path / "cache" / "synth"
    base.mkdir(parents=True)
    source, params = SIM_DATASETS["dlsam-sim"]
    key = hashlib.sha256(json.dumps(["dlsam-sim", source, params, synth_version(source)],
                                     sort_keys=True).encode()).hexdigest()
    stale = base / f".dlsam-sim-{key[:10]}.killed"
    (stale / "partial").mkdir(parents=True)
    code = "from bench.sim.synth import cached_synth; print(cached_synth('dlsam-sim'))"
    env = {**os.environ, "BENCH_CACHE": str(tmp_path / "cache")}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [e for _, e in outs]
    assert len({o.strip() for o, _ in outs}) == 1
    assert sum("generating simulated set dlsam-sim" in e for _, e in outs) == 1   # generated once
    assert not stale.exists()
