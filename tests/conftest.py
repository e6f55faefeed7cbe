"""Shared fixtures: small factories and the shipped samples (never ../shared)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "datasets" / "samples"


@pytest.fixture(scope="session")
def aistpp_episodes():
    from bench.datasets.aistpp import AISTPP

    return AISTPP(SAMPLES / "aistpp").episodes()


@pytest.fixture
def store(tmp_path):
    from bench.run.store import Store

    return Store(tmp_path / "store")


@pytest.fixture(scope="module")
def bench_cache(tmp_path_factory):
    """One feature/checkpoint cache (``$BENCH_CACHE``) per test module, so each module trains or tracks once and
    nothing leaks into the user's cache."""
    mp = pytest.MonkeyPatch()
    path = tmp_path_factory.mktemp("cache")
    mp.setenv("BENCH_CACHE", str(path))
    yield path
    mp.undo()
