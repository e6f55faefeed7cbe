"""Latency protocol: warm-up, then timed iterations of one real-time step at batch 1 with fixed threads."""

from __future__ import annotations

import sys
import time
from typing import Callable

import numpy as np

from bench.core.errors import ConfigError
from bench.core.provenance import thread_count
from bench.core.types import LatencyStats

__all__ = ["measure_latency"]


def measure_latency(step: Callable[[], object], *, warmup: int = 10, iterations: int = 100,
                    threads: int | None = None, what: str = "one real-time step") -> LatencyStats:
    """Time ``step()``: ``warmup`` untimed calls, then ``iterations`` timed ones (perf_counter_ns).

    ``threads`` pins torch's intra-op threads for the measurement when torch is loaded (restored afterwards),
    so numbers from different runs are comparable; it is recorded either way.
    """
    if warmup < 0 or iterations < 1:
        raise ConfigError(f"latency needs warmup >= 0 and iterations >= 1, got {warmup} and {iterations}")
    torch = sys.modules.get("torch")
    previous = torch.get_num_threads() if torch is not None else None
    if torch is not None and threads is not None:
        torch.set_num_threads(threads)
    try:
        for _ in range(warmup):
            step()
        times = np.empty(iterations, dtype=np.float64)
        for i in range(iterations):
            t0 = time.perf_counter_ns()
            step()
            times[i] = (time.perf_counter_ns() - t0) / 1e6
    finally:
        if torch is not None and previous is not None:
            torch.set_num_threads(previous)
    mean = float(times.mean())
    return LatencyStats(
        p50_ms=float(np.percentile(times, 50)),
        p95_ms=float(np.percentile(times, 95)),
        mean_ms=mean,
        fps=1000.0 / mean if mean > 0 else float("inf"),
        warmup=warmup,
        iterations=iterations,
        threads=threads if threads is not None else thread_count(),
        what=what,
    )
