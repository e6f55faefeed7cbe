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
    from bench.results import Store

    return Store(tmp_path / "store")
