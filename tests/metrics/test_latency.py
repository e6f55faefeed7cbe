import time

import pytest

from bench.core.errors import ConfigError
from bench.metrics.latency import measure_latency


def test_latency_protocol_counts_warmup_and_iterations():
    calls = []
    stats = measure_latency(lambda: calls.append(1), warmup=3, iterations=7, threads=1, what="noop")
    assert len(calls) == 10 and stats.warmup == 3 and stats.iterations == 7 and stats.threads == 1
    assert 0 <= stats.p50_ms <= stats.p95_ms and stats.what == "noop"


def test_latency_of_a_known_sleep():
    stats = measure_latency(lambda: time.sleep(0.002), warmup=1, iterations=15)
    assert 1.9 <= stats.p50_ms <= 20.0
    assert stats.fps == pytest.approx(1000.0 / stats.mean_ms)


def test_latency_pins_torch_threads_and_restores_them():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    seen = []
    measure_latency(lambda: seen.append(torch.get_num_threads()), warmup=0, iterations=2, threads=1)
    assert set(seen) == {1} and torch.get_num_threads() == before


def test_latency_rejects_bad_protocol():
    with pytest.raises(ConfigError, match="iterations >= 1"):
        measure_latency(lambda: None, iterations=0)
