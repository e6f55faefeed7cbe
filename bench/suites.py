"""Suites: declared lists of cells.

- ``default``: the fusion slice on the real AIST++ sample (what ``make demo`` runs).
- ``smoke``: every method on every dataset it applies to, on small subsets (``limit``); CI runs it and gates
  on it with ``bench regress`` (under 15 minutes on 2 cores).
- ``full``: the same cells without limits; it builds the published leaderboards and, like every suite,
  resumes cell by cell (stored cells with a matching key are skipped).
"""

from __future__ import annotations

from bench.errors import ConfigError
from bench.runner import Cell

__all__ = ["SUITES", "get_suite", "COVERAGE"]

# (method, dataset, task): every method on every dataset it applies to. A contract test checks that each
# registered method appears here, so a new method cannot be left out of the tables by accident.
COVERAGE: tuple[tuple[str, str, str], ...] = (
    ("hold-last", "aistpp", "fusion"),
    ("ekf", "aistpp", "fusion"),
)

SMOKE_LIMIT = None  # the real AIST++ sample is one sequence: the smoke run uses all of it

SUITES: dict[str, tuple[Cell, ...]] = {
    "default": (
        Cell(method="hold-last", dataset="aistpp", task="fusion"),
        Cell(method="ekf", dataset="aistpp", task="fusion"),
    ),
    "smoke": tuple(Cell(method=m, dataset=d, task=t, limit=SMOKE_LIMIT) for m, d, t in COVERAGE),
    "full": tuple(Cell(method=m, dataset=d, task=t) for m, d, t in COVERAGE),
}


def get_suite(name: str) -> tuple[Cell, ...]:
    if name not in SUITES:
        raise ConfigError(f"unknown suite {name!r} (suites: {', '.join(SUITES)})")
    return SUITES[name]
