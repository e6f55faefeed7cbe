"""The CI latency check: pytest-benchmark medians against the stored run of the same kind of machine.

Timings only compare on the same kind of machine, so the baseline file keeps one stored run per machine kind
(CPU model and CPU count, e.g. ``AMD EPYC x 2``): a run is compared with its own kind's medians, and
``--update`` records or replaces only that kind's entry, leaving the others. A kind with no entry yet is
reported as such (nothing to compare with) and passes. A benchmark fails only when its median is more than
``ratio`` times the stored one (default 3x: generous, because shared CI machines are noisy).
"""

from __future__ import annotations

import json
import math
import os
import platform
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from bench.core import safe_io
from bench.core.errors import ConfigError
from bench.core.provenance import cpu_model
from bench.core.files import atomic_write_bytes
from bench.core.paths import LEADERBOARDS

__all__ = ["LatencyFinding", "fingerprint", "machine_kind", "check", "update", "baselines",
           "DEFAULT_LATENCY_BASELINE"]

DEFAULT_LATENCY_BASELINE = LEADERBOARDS / "latency_baseline.json"


@dataclass(frozen=True, slots=True)
class LatencyFinding:
    name: str
    baseline_ms: float | None
    current_ms: float
    ratio: float | None
    status: str                # "ok", "slower", "new"


def fingerprint() -> dict[str, object]:
    return {"cpu": cpu_model(), "cpu_count": os.cpu_count(), "python": platform.python_version()}


def machine_kind(machine: dict[str, object] | None = None) -> str:
    """The kind a baseline is kept per: CPU model and CPU count, ``"AMD EPYC x 2"``."""
    m = machine or fingerprint()
    return f"{m.get('cpu')} x {m.get('cpu_count')}"


def _medians(bench_json: Path) -> dict[str, float]:
    raw = safe_io.read_json(bench_json, error=safe_io.file_error(ConfigError))
    try:
        out = {str(b["fullname"]): float(b["stats"]["median"]) * 1000.0 for b in raw["benchmarks"]}
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ConfigError(f"{bench_json}: expected a pytest-benchmark JSON file ({type(exc).__name__}: "
                          f"{str(exc)[:100]})") from None
    bad = [k for k, v in out.items() if not math.isfinite(v) or v < 0]
    if bad:
        raise ConfigError(f"{bench_json}: benchmark {bad[0]}: expected a finite median time")
    return out


def baselines(baseline: Path = DEFAULT_LATENCY_BASELINE) -> dict[str, dict]:
    """Machine kind -> {"machine", "median_ms", "recorded_at"} of the baseline file (empty when absent)."""
    if not baseline.exists():
        return {}
    base = safe_io.read_json(baseline, error=safe_io.file_error(ConfigError))
    if isinstance(base, dict) and base.get("schema_version") == 1 and isinstance(base.get("machine"), dict):
        base = {"schema_version": 2, "machines": {machine_kind(base["machine"]): {
            "machine": base["machine"], "median_ms": base.get("median_ms")}}}        # one machine, the old form
    shape = ("expected {'schema_version': 2, 'machines': {KIND: {'machine': {...}, 'median_ms': {NAME: "
             "milliseconds}}}}")
    if not isinstance(base, dict) or base.get("schema_version") != 2 or not isinstance(base.get("machines"), dict):
        raise ConfigError(f"{baseline}: {shape}")
    for kind, entry in base["machines"].items():
        medians = entry.get("median_ms") if isinstance(entry, dict) else None
        if not isinstance(medians, dict) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in medians.values()):
            raise ConfigError(f"{baseline}: machines.{kind}: {shape}")
    return base["machines"]


def update(bench_json: Path, baseline: Path = DEFAULT_LATENCY_BASELINE) -> int:
    """Record ``bench_json``'s medians as this machine kind's baseline; other kinds' entries are kept."""
    machines = dict(baselines(baseline))
    medians = _medians(bench_json)
    machines[machine_kind()] = {"machine": fingerprint(), "median_ms": medians,
                                "recorded_at": datetime.now(timezone.utc).replace(microsecond=0).isoformat()}
    data = {"schema_version": 2, "machines": dict(sorted(machines.items()))}
    atomic_write_bytes(baseline, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())
    return len(medians)


def check(bench_json: Path, baseline: Path = DEFAULT_LATENCY_BASELINE, *,
          ratio: float = 3.0) -> tuple[bool, list[LatencyFinding]]:
    """(this machine kind has a baseline, findings). Without one every finding is "new" and nothing can fail."""
    if ratio <= 1:
        raise ConfigError(f"--ratio must be above 1, got {ratio}")
    if not baseline.exists():
        raise ConfigError(f"{baseline}: no latency baseline; create one with `bench latency-check FILE --update`")
    entry = baselines(baseline).get(machine_kind())
    stored = entry["median_ms"] if entry else {}
    current = _medians(bench_json)
    findings = []
    for name, ms in sorted(current.items()):
        old = stored.get(name)
        if old is None:
            findings.append(LatencyFinding(name, None, ms, None, "new"))
            continue
        r = ms / old if old > 0 else float("inf")
        findings.append(LatencyFinding(name, old, ms, r, "slower" if r > ratio else "ok"))
    return entry is not None, findings
