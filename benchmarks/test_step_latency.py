"""Latency of one real-time step (batch 1, one thread) for every method with an on-line step.

Run: ``.venv/bin/python -m pytest benchmarks/test_step_latency.py --benchmark-only --benchmark-json=out.json``,
then ``bench latency-check out.json`` compares the medians with leaderboards/latency_baseline.json (CI does).
"""

import pytest

from bench.registries import baselines, datasets
from bench.tasks import task_impl

FUSION_METHODS = [n for n in baselines if "fusion" in baselines.get(n).tasks]


@pytest.fixture(scope="module")
def fusion_episode():
    ds = datasets.get("aistpp")()
    return task_impl("fusion").prepare(ds.episodes(), seed=0)[1]  # the 400 ms variant: the longest step


@pytest.mark.parametrize("method", FUSION_METHODS)
def test_fusion_step(benchmark, method, fusion_episode):
    step = baselines.get(method)().latency_step(fusion_episode)
    assert step is not None
    benchmark.extra_info["what"] = f"{method}: one real-time fusion step, batch 1"
    benchmark.pedantic(step, rounds=200, warmup_rounds=10, iterations=1)
