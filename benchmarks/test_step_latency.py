"""Latency of one real-time step (batch 1, one thread) for every method with an on-line step.

Run: ``.venv/bin/python -m pytest benchmarks/test_step_latency.py --benchmark-only -s``; with
``--benchmark-json=out.json`` then ``bench latency-check out.json`` compares the medians with
leaderboards/latency_baseline.json (CI does). Learned methods are fitted first on the same training fold as
the smoke suite's cells, so after a smoke run their checkpoints load from the cache instead of training.
The paper's figures (D-LSAM on a Meta Quest 3) are printed beside ours; they are not comparable one to one.
"""

import pytest

from bench.methods.registry import methods as baselines
from bench.datasets.registry import datasets
from bench.tasks import task_impl

FUSION_METHODS = [n for n in baselines if "fusion" in baselines.get(n).tasks]
PAPER_MS = {"dlsam": 100.5, "dlsam-m4": 41.8}   # paper 001, Tables 5-6: inference time on a Quest 3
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


def _time(benchmark, name: str, step) -> None:
    benchmark.extra_info["what"] = f"{name}: one real-time step, batch 1"
    if name in PAPER_MS:
        benchmark.extra_info["paper_ms"] = PAPER_MS[name]
    benchmark.pedantic(step, rounds=50, warmup_rounds=5, iterations=1)
    if benchmark.stats is not None:   # None under --benchmark-disable (one plain call)
        MEASURED[name] = benchmark.stats.stats.median * 1000.0


@pytest.mark.parametrize("method", FUSION_METHODS)
def test_fusion_step(benchmark, method, fusion_fold):
    train, episode = fusion_fold
    model = baselines.get(method)()
    model.fit(train, "fusion")
    step = model.latency_step(episode)
    assert step is not None
    _time(benchmark, method, step)


def test_skeleton_cnn_step(benchmark):
    ds = datasets.get("cad60-sim")()
    train, test = ds.folds("loso")[0]
    task = task_impl("action")
    model = baselines.get("skeleton-cnn")()
    model.fit(task.prepare(train, seed=0), "action")
    _time(benchmark, "skeleton-cnn", model.latency_step(task.prepare(test[:1], seed=0)[0]))
