"""pytest-benchmark suites: run with ``python -m pytest benchmarks --benchmark-only -s``."""

import time
from typing import Callable

import pytest


def _best_of(fn: Callable[[], object], rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


@pytest.fixture
def best_of() -> Callable[[Callable[[], object], int], float]:
    """``best_of(fn, rounds)``: the fastest of ``rounds`` wall-clock runs of ``fn()``, in seconds (the
    reference side of a speed ratio; our side is timed by pytest-benchmark)."""
    return _best_of
