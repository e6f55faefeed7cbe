"""Latency of one real-time step (batch 1, one thread) for every method with an on-line step.

Run: ``.venv/bin/python -m pytest benchmarks/test_step_latency.py --benchmark-only -s``; with
``--benchmark-json=out.json`` then ``bench latency-check out.json`` compares the medians with
leaderboards/latency_baseline.json (CI does). Learned methods are fitted first on the same training fold as
the smoke suite's cells, so after a smoke run their checkpoints load from the cache instead of training.
The paper's figures (D-LSAM on a Meta Quest 3) are printed beside ours; they are not comparable one to one.

Goals: ``ekf`` / ``ekf-ca`` under 0.1 ms, ``dlsam-m4`` under 5 ms. The Kalman filters are also timed against
their reference, the same filter re-run through every buffered real-time frame at each step
(``KalmanFusion.reprocess``), the two timed in alternate rounds, with the poses of both asserted equal to
1e-9 m on the timed episode. Absolute times are not asserted here (they only compare on one kind of machine):
``bench latency-check`` gates them against the stored run of the same machine kind; the ratio to the reference
is asserted.
"""

import numpy as np
import pytest

from bench.methods.registry import methods as baselines
from bench.datasets.registry import datasets
from bench.methods.ekf import KalmanFusion
from bench.tasks import task_impl

FUSION_METHODS = [n for n in baselines if "fusion" in baselines.get(n).tasks]
PAPER_MS = {"dlsam": 100.5, "dlsam-m4": 41.8}   # paper 001, Tables 5-6: inference time on a Quest 3
GOAL_MS = {"ekf": 0.1, "ekf-ca": 0.1, "dlsam-m4": 5.0}
WHAT = {"hold-last": "repeat the last full-body pose", "ekf": "constant-velocity Kalman filter",
        "ekf-ca": "constant-acceleration Kalman filter", "dlsam": "initial D-LSAM design, 12 sequential frames",
        "dlsam-m4": "D-LSAM Method 4, batch correction",
        "dlsam-m4-keep": "D-LSAM Method 4, measured real-time joints kept", "dlspf": "D-LSAM particle filter",
        "skeleton-cnn": "skeleton CNN, one 30-frame window"}
MEASURED: dict[str, float] = {}


@pytest.fixture(scope="module")
def fusion_fold():
    ds = datasets.get("dlsam-sim")()
    train, test = ds.split("dlsam-1-2")
    task = task_impl("fusion")
    return task.prepare(train, seed=0), task.prepare(test[:1], seed=0)[1]   # the 400 ms variant: the longest step


@pytest.fixture(scope="module", autouse=True)
def report():
    try:
        import torch  # the latency protocol pins torch to one thread, as the run records do
    except ImportError:
        torch = None
    before = torch.get_num_threads() if torch is not None else None
    if torch is not None:
        torch.set_num_threads(1)
    yield
    if torch is not None:
        torch.set_num_threads(before)
    if MEASURED:
        print("\none real-time step, batch 1, 1 thread (median ms)   [paper 001 on a Meta Quest 3]")
        for name, ms in sorted(MEASURED.items()):
            paper = f"   [{PAPER_MS[name]:.1f} ms]" if name in PAPER_MS else ""
            print(f"  {name:<14} {ms:9.3f} ms{paper}")


def _time(benchmark, perf, name: str, step, section: str = "fusion") -> float | None:
    benchmark.extra_info["what"] = f"{name}: one real-time step, batch 1"
    if name in PAPER_MS:
        benchmark.extra_info["paper_ms"] = PAPER_MS[name]
    benchmark.pedantic(step, rounds=50, warmup_rounds=5, iterations=1)
    if benchmark.stats is None:   # None under --benchmark-disable (one plain call)
        return None
    ms = MEASURED[name] = benchmark.stats.stats.median * 1000.0
    small = " (small config)" if name.startswith(("dlsam", "dlspf", "skeleton")) else ""
    perf.figure(f"{section}.step.{name}", ms, unit="ms", better="lower", goal=GOAL_MS.get(name), floor=None,
                section=section, what=f"`{name}`: {WHAT.get(name, 'one real-time step')}{small}, median of 50",
                reference=f"paper 001: {PAPER_MS[name]} ms on a Meta Quest 3, full model" if name in PAPER_MS else None)
    return ms


@pytest.mark.parametrize("method", FUSION_METHODS)
def test_fusion_step(benchmark, perf, paired_timings, method, fusion_fold):
    train, episode = fusion_fold
    model = baselines.get(method)()
    model.fit(train, "fusion")
    step = model.latency_step(episode)
    assert step is not None
    ms = _time(benchmark, perf, method, step)
    if not isinstance(model, KalmanFusion):
        return
    # the Kalman filters: the closed-form propagation against re-running the filter through the buffer
    reference = baselines.get(method)()
    reference.reprocess = True
    ref_step = reference.latency_step(episode)
    ours_pose, ref_pose = model.predict([episode])[0].joints3d, reference.predict([episode])[0].joints3d
    np.testing.assert_allclose(ours_pose, ref_pose, rtol=0, atol=1e-9)
    np.testing.assert_allclose(step(), ref_step(), rtol=0, atol=1e-9)
    if ms is None:
        return
    # the ratio from the two timed round by round (ours alone, as timed above, is the step figure)
    ours_s, ref_s = paired_timings(step, ref_step, 50, warmup=5)
    ref_ms = float(np.median(ref_s)) * 1000.0
    ours_ms = float(np.median(ours_s)) * 1000.0
    perf.figure(f"fusion.ratio.{method}", ref_ms / ours_ms, unit="x", floor=3.0, section="fusion",
                what=f"`{method}` step, closed-form propagation vs re-running the filter through the "
                     f"{episode.streams[1].delay * 1000:.0f} ms buffer (same poses to 1e-9 m)",
                reference=f"re-run: {ref_ms:.3f} ms (median of 50)")


def test_skeleton_cnn_step(benchmark, perf):
    ds = datasets.get("cad60-sim")()
    train, test = ds.folds("loso")[0]
    task = task_impl("action")
    model = baselines.get("skeleton-cnn")()
    model.fit(task.prepare(train, seed=0), "action")
    _time(benchmark, perf, "skeleton-cnn", model.latency_step(task.prepare(test[:1], seed=0)[0]), section="action")
