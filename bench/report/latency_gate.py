"""The CI latency check: pytest-benchmark medians against a stored run, on a matching machine only.

Timings only compare on the same kind of machine, so the baseline stores a fingerprint (CPU model, CPU count,
Python version); on another machine the check reports and passes. A benchmark fails only when its median is
more than ``ratio`` times the stored one (default 3x: generous, because shared CI machines are noisy).
"""

from __future__ import annotations

import json
import math
import os
import platform
from dataclasses import dataclass
from pathlib import Path

from bench.core import safe_io
from bench.core.errors import ConfigError
from bench.core.provenance import cpu_model
from bench.core.files import atomic_write_bytes
from bench.core.paths import LEADERBOARDS

__all__ = ["LatencyFinding", "fingerprint", "check", "update", "DEFAULT_LATENCY_BASELINE"]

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


def update(bench_json: Path, baseline: Path = DEFAULT_LATENCY_BASELINE) -> int:
    data = {"schema_version": 1, "machine": fingerprint(), "median_ms": _medians(bench_json)}
    atomic_write_bytes(baseline, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())
    return len(data["median_ms"])


def check(bench_json: Path, baseline: Path = DEFAULT_LATENCY_BASELINE, *,
          ratio: float = 3.0) -> tuple[bool, list[LatencyFinding]]:
    """(machine matches, findings). Findings are computed either way; only a match may fail the gate."""
    if ratio <= 1:
        raise ConfigError(f"--ratio must be above 1, got {ratio}")
    if not baseline.exists():
        raise ConfigError(f"{baseline}: no latency baseline; create one with `bench latency-check FILE --update`")
    base = safe_io.read_json(baseline, error=safe_io.file_error(ConfigError))
    if not isinstance(base, dict) or not isinstance(base.get("median_ms"), dict) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in base["median_ms"].values()):
        raise ConfigError(f"{baseline}: expected {{'median_ms': {{NAME: milliseconds}}, 'machine': {{...}}}}")
    current = _medians(bench_json)
    findings = []
    for name, ms in sorted(current.items()):
        old = base["median_ms"].get(name)
        if old is None:
            findings.append(LatencyFinding(name, None, ms, None, "new"))
            continue
        r = ms / old if old > 0 else float("inf")
        findings.append(LatencyFinding(name, old, ms, r, "slower" if r > ratio else "ok"))
    return base.get("machine") == fingerprint(), findings
