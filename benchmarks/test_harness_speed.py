"""The harness itself: `bench leaderboard` over the committed store.

The build (tables, CSVs, plots, the HTML page) over a copy of ``leaderboards/results`` into a scratch folder,
timed once after one warm-up build (the first build of a process also pays matplotlib's start-up). Every record
file is parsed once per build (asserted by counting the parses); the time is stated per 100 records. Plot
drawing is most of it.

Run: ``.venv/bin/python -m pytest benchmarks/test_harness_speed.py --benchmark-only -s``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from bench.report.leaderboard import build
from bench.run import store as store_mod
from bench.run.store import DEFAULT_STORE, Store


def test_leaderboard_build(benchmark, perf, tmp_path: Path, monkeypatch) -> None:
    shutil.copytree(DEFAULT_STORE, tmp_path / "store")
    store = Store(tmp_path / "store")
    n = len(list(store.records_dir.glob("*.json")))
    build(Store(store.root), tmp_path / "warm-up")

    parses: list[str] = []
    real = store_mod.read_record
    monkeypatch.setattr(store_mod, "read_record", lambda p: parses.append(p.name) or real(p))

    def one_build() -> None:
        parses.clear()
        build(Store(store.root), tmp_path / "out")       # a fresh Store: nothing parsed before the build

    benchmark.pedantic(one_build, rounds=2, iterations=1, warmup_rounds=0)
    assert len(parses) == n and len(set(parses)) == n, "each record parsed once per build"
    if benchmark.stats is None:
        return
    seconds = benchmark.stats.stats.min
    perf.figure("harness.leaderboard_per_100_records", seconds / n * 100, unit="s", better="lower", floor=None,
                section="harness", what=f"`bench leaderboard` (tables, CSVs, plots, page) over the committed store "
                                        f"({n} records, each parsed once), per 100 records",
                reference=f"{seconds:.1f} s for the {n} records")
