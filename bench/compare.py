"""Compare two run records, or two stores cell by cell: per-metric differences and whether the CIs overlap.

Overlapping 95% intervals do not prove two results equal, and disjoint ones are a conservative sign of a real
difference (roughly p < 0.006 for two independent normal estimates); the table says which, nothing more.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bench.errors import ConfigError
from bench.results import Store, record_from_json
from bench.types import RunRecord

__all__ = ["Difference", "compare_records", "compare_paths"]


@dataclass(frozen=True, slots=True)
class Difference:
    cell: str
    metric: str
    a: float | None
    b: float | None
    delta: float | None            # b - a
    better: str                    # "a", "b", "same" or "–" when a side is missing
    ci_overlap: bool | None        # None when either side has no CI
    unit: str


def _load(path: Path) -> dict[str, RunRecord]:
    if path.is_dir():
        store = Store(path)
        recs = {p.stem: r for p, r in store.records()}
        if not recs:
            raise ConfigError(f"{path}: no run records (expected a store with records/*.json)")
        return recs
    if not path.is_file():
        raise ConfigError(f"{path}: no such record or store")
    return {path.stem: record_from_json(path.read_text(), path)}


def compare_records(a: RunRecord, b: RunRecord, cell: str = "") -> list[Difference]:
    out = []
    bm = {m.name: m for m in b.metrics}
    names = [m.name for m in a.metrics] + [n for n in bm if n not in {m.name for m in a.metrics}]
    am = {m.name: m for m in a.metrics}
    for name in names:
        x, y = am.get(name), bm.get(name)
        if x is None or y is None:
            m = x or y
            out.append(Difference(cell, name, x and x.value, y and y.value, None, "–", None, m.unit))
            continue
        delta = y.value - x.value
        sign = delta if x.direction == "higher" else -delta
        better = "same" if delta == 0 else ("b" if sign > 0 else "a")
        overlap = None
        if None not in (x.ci_low, x.ci_high, y.ci_low, y.ci_high):
            overlap = bool(x.ci_low <= y.ci_high and y.ci_low <= x.ci_high)
        out.append(Difference(cell, name, x.value, y.value, delta, better, overlap, x.unit))
    return out


def compare_paths(a: Path, b: Path) -> list[Difference]:
    """Two record files, or two stores (matched cell by cell on the record name)."""
    ra, rb = _load(a), _load(b)
    if len(ra) == 1 and len(rb) == 1:
        (ka, va), (kb, vb) = next(iter(ra.items())), next(iter(rb.items()))
        return compare_records(va, vb, ka if ka == kb else f"{ka} vs {kb}")
    common = sorted(set(ra) & set(rb))
    if not common:
        raise ConfigError(f"{a} and {b} share no cells")
    return [d for cell in common for d in compare_records(ra[cell], rb[cell], cell)]
