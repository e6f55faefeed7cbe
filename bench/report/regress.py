"""The CI gate: compare a store with leaderboards/baseline.json and fail on a metric regression.

baseline.json::

    {"schema_version": 1,
     "cells": {"<cell stem>": {"<metric>": {"value": 0.0376, "direction": "lower", "tolerance": 0.00075}}}}

A metric regresses when it moves in the bad direction by more than its tolerance (in the metric's unit). A
tracked cell missing from the store, or a tracked metric missing from its record, also fails the gate.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from bench.core import safe_io
from bench.core.errors import ConfigError, StoreError
from bench.core.files import atomic_write_bytes
from bench.run.store import Store
from bench.core.paths import LEADERBOARDS

__all__ = ["Finding", "compare", "update_baseline", "DEFAULT_BASELINE", "RELATIVE_TOLERANCE"]

DEFAULT_BASELINE = LEADERBOARDS / "baseline.json"
RELATIVE_TOLERANCE = 0.02   # default on --update: 2% of the value ...
ABSOLUTE_TOLERANCE = 1e-6   # ... but never less than this


@dataclass(frozen=True, slots=True)
class Finding:
    cell: str
    metric: str
    status: str              # "ok", "improved", "regressed", "missing", "unreadable", "not finite"
    baseline: float | None
    current: float | None
    tolerance: float | None
    direction: str | None
    note: str = ""           # why, for "unreadable" (the record's error) and "missing"

    @property
    def failed(self) -> bool:
        return self.status in ("regressed", "missing", "unreadable", "not finite")


def _load_baseline(path: Path) -> dict:
    if not path.exists():
        raise ConfigError(f"{path}: no baseline; create one with `bench regress --update`")
    raw = safe_io.read_json(path, error=safe_io.file_error(ConfigError))
    if not isinstance(raw, dict) or raw.get("schema_version") != 1 or not isinstance(raw.get("cells"), dict):
        raise ConfigError(f"{path}: expected {{'schema_version': 1, 'cells': {{...}}}}")
    for cell, metrics in raw["cells"].items():
        if not isinstance(metrics, dict):
            raise ConfigError(f"{path}: cells.{cell} must map metric names to entries, got {type(metrics).__name__}")
        for metric, entry in metrics.items():
            ok = (isinstance(entry, dict) and {"value", "direction", "tolerance"} <= set(entry)
                  and entry["direction"] in ("lower", "higher")
                  and all(isinstance(entry[k], (int, float)) and not isinstance(entry[k], bool)
                          and math.isfinite(entry[k]) for k in ("value", "tolerance"))
                  and entry["tolerance"] >= 0)
            if not ok:
                raise ConfigError(f"{path}: cells.{cell}.{metric} needs value, direction lower|higher and "
                                  f"tolerance >= 0, got {entry}")
    return raw


def compare(store: Store, baseline_path: Path = DEFAULT_BASELINE) -> list[Finding]:
    baseline = _load_baseline(baseline_path)
    findings = []
    for cell in sorted(baseline["cells"]):
        problem = ""
        try:
            rec = store.get(cell)
        except StoreError as exc:        # a corrupt record fails the gate, named, instead of passing as absent
            rec, problem = None, str(exc)
        for metric in sorted(baseline["cells"][cell]):
            entry = baseline["cells"][cell][metric]
            base, tol, direction = float(entry["value"]), float(entry["tolerance"]), entry["direction"]
            if problem:
                findings.append(Finding(cell, metric, "unreadable", base, None, tol, direction, problem))
                continue
            try:
                current = rec.metric(metric).value if rec is not None else None
            except KeyError:
                current = None
            if current is None:
                note = f"no record {cell} in {store.root}" if rec is None else f"the record has no {metric}"
                findings.append(Finding(cell, metric, "missing", base, None, tol, direction, note))
                continue
            if not math.isfinite(current):
                findings.append(Finding(cell, metric, "not finite", base, current, tol, direction))
                continue
            worse = current - base if direction == "lower" else base - current
            status = "regressed" if worse > tol else ("improved" if worse < -tol else "ok")
            findings.append(Finding(cell, metric, status, base, current, tol, direction))
    return findings


def update_baseline(store: Store, baseline_path: Path = DEFAULT_BASELINE) -> int:
    """Rewrite the baseline from every record in the store; returns the number of tracked metrics."""
    cells: dict[str, dict] = {}
    for path, rec in store.records():
        cells[path.stem] = {
            m.name: {"value": m.value, "direction": m.direction,
                     "tolerance": max(abs(m.value) * RELATIVE_TOLERANCE, ABSOLUTE_TOLERANCE)}
            for m in rec.metrics
        }
    if not cells:
        raise ConfigError(f"store {store.root} holds no records; run a suite before `bench regress --update`")
    data = json.dumps({"schema_version": 1, "cells": cells}, indent=2, sort_keys=True) + "\n"
    atomic_write_bytes(baseline_path, data.encode())
    return sum(len(v) for v in cells.values())
