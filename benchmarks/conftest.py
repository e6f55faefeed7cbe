"""pytest-benchmark suites: run with ``make bench`` (or ``python -m pytest benchmarks --benchmark-only -s``).

Every benchmark states its figures through the ``perf`` fixture: a value (a speed ratio against a reference, a
time, a rate), its unit, the goal it is held to and the floor it must not fall below (the benchmark fails there,
so a regression is caught), and, where cost grows with size, a table of time against size. With
``--perf-json PATH`` (``make bench`` gives ``leaderboards/performance.json``) the figures of the run are written
there with the machine and code version they come from; the README's Performance section is generated from that
file (``python -m bench.report.performance``) and a test checks the two agree.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Sequence

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--perf-json", default=None, metavar="PATH",
                     help="write this run's figures (values, goals, floors, growth tables, machine) to PATH")


def _timings(fn: Callable[[], object], rounds: int, warmup: int = 0) -> list[float]:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return times


def _best_of(fn: Callable[[], object], rounds: int) -> float:
    return min(_timings(fn, rounds))


@pytest.fixture
def best_of() -> Callable[[Callable[[], object], int], float]:
    """``best_of(fn, rounds)``: the fastest of ``rounds`` wall-clock runs of ``fn()``, in seconds (the
    reference side of a speed ratio; our side is timed by pytest-benchmark)."""
    return _best_of


@pytest.fixture
def timings() -> Callable[..., list[float]]:
    """``timings(fn, rounds, warmup=0)``: the wall-clock seconds of each of ``rounds`` runs of ``fn()`` after
    ``warmup`` untimed ones (a reference timed the way pytest-benchmark times ours, e.g. for its median)."""
    return _timings


def _paired_timings(ours: Callable[[], object], reference: Callable[[], object], rounds: int,
                    warmup: int = 0) -> tuple[list[float], list[float]]:
    for _ in range(warmup):
        ours()
        reference()
    a, b = [], []
    for _ in range(rounds):
        t = time.perf_counter()
        ours()
        a.append(time.perf_counter() - t)
        t = time.perf_counter()
        reference()
        b.append(time.perf_counter() - t)
    return a, b


@pytest.fixture
def paired_timings() -> Callable[..., tuple[list[float], list[float]]]:
    """``paired_timings(ours, reference, rounds, warmup=0)``: the wall-clock seconds of each run of both,
    interleaved round by round, so a ratio of their medians is not moved by the machine's speed drifting
    between two separate timing loops (a shared VM's can halve within a minute)."""
    return _paired_timings


class Perf:
    """The figures of one benchmark run, in the order they were stated."""

    def __init__(self) -> None:
        self.figures: dict[str, dict] = {}
        self.tables: dict[str, dict] = {}

    def figure(self, key: str, value: float, *, unit: str, what: str, goal: float | None = None,
               floor: float | None | str = "goal", better: str = "higher", reference: str | None = None,
               section: str = "other", detail: dict | None = None) -> None:
        """State one figure. ``unit`` is ``x`` for a ratio (ours faster by), or ``ms``, ``s``, ``MB/s``,
        ``fps``...; ``better`` says which way is good. ``goal``: the target it is held to (shown with whether it
        is met); ``floor``: the value it must not pass the wrong way, asserted here (default: the goal; None:
        not asserted, for absolute times that only compare on one kind of machine)."""
        if better not in ("higher", "lower"):
            raise ValueError(f"better must be 'higher' or 'lower', got {better!r}")
        if not math.isfinite(value):
            raise AssertionError(f"{key}: {value!r} is not a finite {unit}")
        floor = goal if floor == "goal" else floor
        self.figures[key] = {"what": what, "value": float(value), "unit": unit, "better": better,
                             "goal": goal, "floor": floor, "reference": reference, "section": section,
                             "detail": detail or {}}
        if floor is not None:
            ok = value >= floor if better == "higher" else value <= floor
            assert ok, (f"{key}: {value:.4g} {unit} is {'below' if better == 'higher' else 'above'} its floor "
                        f"{floor:g} {unit} ({what})")

    def table(self, key: str, *, what: str, size: str, sizes: Sequence[float], seconds: Sequence[float],
              section: str = "other", growth: str = "linear") -> None:
        """Time against size: ``sizes`` (e.g. images, sequences, MB) and the seconds each took; ``growth``
        states the expected order, shown with the measured exponent of a log-log fit."""
        if len(sizes) != len(seconds) or len(sizes) < 2:
            raise ValueError(f"{key}: expected two or more (size, seconds) pairs")
        s = [math.log(x) for x in sizes]
        t = [math.log(max(y, 1e-12)) for y in seconds]
        ms, mt = sum(s) / len(s), sum(t) / len(t)
        slope = sum((a - ms) * (b - mt) for a, b in zip(s, t)) / sum((a - ms) ** 2 for a in s)
        self.tables[key] = {"what": what, "size": size, "sizes": [float(x) for x in sizes],
                            "seconds": [float(y) for y in seconds], "growth": growth, "exponent": slope,
                            "section": section}


PERF = Perf()


@pytest.fixture
def perf(benchmark) -> Perf:
    """The run's :class:`Perf` recorder. Under ``--benchmark-disable`` nothing is timed, so figures stated from
    ``benchmark.stats`` are skipped by the benchmarks themselves."""
    return PERF


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    path = session.config.getoption("--perf-json")
    if not path or not (PERF.figures or PERF.tables):
        return
    if exitstatus != 0:   # a failed or interrupted run leaves the committed figures as they were
        print(f"\nperf: the run did not pass; {path} not written")
        return
    from bench.report.performance import write_run

    write_run(path, PERF.figures, PERF.tables, argv=session.config.invocation_params.args)
    print(f"\nperf: {len(PERF.figures)} figures, {len(PERF.tables)} growth tables written to {path}")
