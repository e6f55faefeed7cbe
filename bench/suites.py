"""Suites: declared lists of cells. ``default`` is what ``make demo`` runs on the shipped data."""

from __future__ import annotations

from bench.errors import ConfigError
from bench.runner import Cell

__all__ = ["SUITES", "get_suite"]

SUITES: dict[str, tuple[Cell, ...]] = {
    "default": (
        Cell(method="hold-last", dataset="aistpp", task="fusion"),
        Cell(method="ekf", dataset="aistpp", task="fusion"),
    ),
}


def get_suite(name: str) -> tuple[Cell, ...]:
    if name not in SUITES:
        raise ConfigError(f"unknown suite {name!r} (suites: {', '.join(SUITES)})")
    return SUITES[name]
