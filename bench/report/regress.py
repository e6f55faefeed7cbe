"""The CI gate: compare a store with leaderboards/baseline.json and fail on a metric regression.

baseline.json (schema 2)::

    {"schema_version": 2,
     "derivation": "<how the tolerances were derived: DERIVATION>",
     "cells": {"<seed-0 record stem>": {"<metric>": {
         "value": 0.0376, "direction": "lower", "tolerance": 0.0021,
         "derived": "3 x sd over seeds 0,1,2 (sd 0.0007, range 0.0013, floor 1e-06)", "seeds": [0, 1, 2]}}}}

``bench regress --update`` (:func:`update_baseline`) writes one entry per published cell, i.e. per seed-0
record of the store, for every metric of that record. The value is the seed-0 record's (the cell a smoke run
reproduces); the tolerance is how far a rerun of that cell may honestly land from it:

- a method whose output depends on the seed (``Method.seeded``) with the same cell stored at other seeds
  (the stem with ``seed0`` replaced, same suffixes, same key apart from the seed):
  ``max(3 x sample sd over the seeds, max - min over the seeds, floor)``, where
  ``floor = max(1e-6, 1e-9 x max(1, |value|))`` (in the metric's unit) keeps a cell whose seeds happened to agree
  from failing on rounding. A model retrained on another CPU is another draw of the training noise, which the
  seeds measure; 3 sd of three seeds is a wide but honest band (the sd of three values is itself uncertain);
- such a method stored at seed 0 only: the reproduction tolerance of ``bench compare --check``
  (:func:`bench.report.compare.tolerance`; "one seed only" in ``derived``), until more seeds are run;
- a method whose output does not depend on the seed: the same cross-machine reproduction tolerance (float64
  methods: rounding only; float32 or iteratively optimised ones: half the 95% CI, 2% of the value or 1e-6).

Each entry's ``derived`` says which rule (and which term) gave its tolerance; ``seeds`` lists the seeds it
measured. A schema-1 baseline (flat 2% tolerances) is refused with a message to regenerate it: a gate whose
tolerances are not measured is the thing this schema replaces.

:func:`compare` checks every baseline cell, or only ``subset`` (``bench regress --suite smoke``: the stems the
suite writes, :func:`suite_stems`), where a stem with no baseline entry fails: the baseline must cover the gate.
A metric fails when it moves in the bad direction by more than its tolerance, when the record lacks it, when
the record is missing or unreadable, and when its value is NaN or infinite. The store refuses a record holding
a non-finite value as a whole (bench.run.store), so the gate reads such a file once more to name the metrics
that are not finite; the others in it are "unreadable". Every finding carries the record file it is about.
"""

from __future__ import annotations

import json
import math
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Mapping, Sequence

from bench.core import safe_io
from bench.core.errors import ConfigError, RegistryError, StoreError
from bench.core.files import atomic_write_bytes
from bench.core.paths import LEADERBOARDS
from bench.core.types import MetricValue, RunRecord
from bench.report.compare import EXACT_RTOL, IDENTITY_FIELDS, TRAINED_ATOL, TRAINED_RTOL, metric_tolerance
from bench.run.store import Store, cell_stem, stream_suffix
from bench.tasks.streaming import LatencyModel

if TYPE_CHECKING:
    from bench.run.runner import Cell

__all__ = ["Finding", "compare", "update_baseline", "suite_stems", "DEFAULT_BASELINE", "SCHEMA_VERSION",
           "DERIVATION", "SD_FACTOR"]

DEFAULT_BASELINE = LEADERBOARDS / "baseline.json"
SCHEMA_VERSION = 2
SD_FACTOR = 3.0
FAILING = ("regressed", "missing", "unreadable", "not finite", "no baseline")
DERIVATION = (
    f"One entry per seed-0 record of the store, every metric; value: the seed-0 record's. Tolerance of a method "
    f"whose output depends on the seed (Method.seeded), with the same cell stored at other seeds (same stem but "
    f"the seed, same key): max({SD_FACTOR:g} x the sample sd over the seeds, max - min over the seeds, "
    f"max({TRAINED_ATOL:g}, {EXACT_RTOL:g} x max(1, |value|))). Such a method stored at seed 0 only, and every "
    f"method whose output does not depend on the seed: the cross-machine reproduction tolerance of `bench compare "
    f"--check` (bench.report.compare.tolerance: {EXACT_RTOL:g} x max(1, |value|) for float64 methods, else "
    f"max(half the 95% CI width, {TRAINED_RTOL:g} x |value|, {TRAINED_ATOL:g})). Each entry's 'derived' names the "
    f"rule and term that gave its tolerance, 'seeds' the seeds measured."
)


@dataclass(frozen=True, slots=True)
class Finding:
    cell: str
    metric: str
    status: str              # "ok", "improved", or one of FAILING
    baseline: float | None
    current: float | None
    tolerance: float | None
    direction: str | None
    record: str              # the record file: <store>/records/<cell>.json
    note: str = ""           # why, for the failing statuses other than "regressed"
    derived: str = ""        # how the tolerance was derived (the baseline entry's "derived")

    @property
    def failed(self) -> bool:
        return self.status in FAILING


def _number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_entry(path: Path, where: str, entry: object) -> None:
    if not isinstance(entry, dict):
        raise ConfigError(f"{path}: {where}: expected an object with value, direction, tolerance, derived and "
                          f"seeds, found {type(entry).__name__}")
    missing = [k for k in ("value", "direction", "tolerance", "derived", "seeds") if k not in entry]
    if missing:
        raise ConfigError(f"{path}: {where}: missing {', '.join(missing)}")
    if not _number(entry["value"]):
        raise ConfigError(f"{path}: {where}.value: expected a finite number, found {str(entry['value'])[:60]!r}")
    if entry["direction"] not in ("lower", "higher"):
        raise ConfigError(f"{path}: {where}.direction: expected 'lower' or 'higher', found "
                          f"{str(entry['direction'])[:60]!r}")
    if not _number(entry["tolerance"]) or entry["tolerance"] < 0:
        raise ConfigError(f"{path}: {where}.tolerance: expected a finite number >= 0, found "
                          f"{str(entry['tolerance'])[:60]!r}")
    if not isinstance(entry["derived"], str) or not entry["derived"].strip():
        raise ConfigError(f"{path}: {where}.derived: expected a text saying how the tolerance was derived")
    seeds = entry["seeds"]
    if (not isinstance(seeds, list) or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**31 for s in seeds)):
        raise ConfigError(f"{path}: {where}.seeds: expected a non-empty list of seeds (integers >= 0), found "
                          f"{str(seeds)[:60]!r}")


def _load_baseline(path: Path) -> dict:
    if not path.exists():
        raise ConfigError(f"{path}: no baseline; create one with `bench regress --update`")
    raw = safe_io.read_json(path, error=safe_io.file_error(ConfigError))
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a JSON object, found {type(raw).__name__}")
    version = raw.get("schema_version")
    if version == 1:
        raise ConfigError(f"{path}: schema_version 1 (flat 2% tolerances) is no longer read; regenerate it with "
                          f"`bench regress --update` (schema {SCHEMA_VERSION}: tolerances from each metric's "
                          f"seed spread)")
    if version != SCHEMA_VERSION:
        raise ConfigError(f"{path}: schema_version: expected {SCHEMA_VERSION}, found {str(version)[:60]!r}")
    if not isinstance(raw.get("derivation"), str) or not raw["derivation"].strip():
        raise ConfigError(f"{path}: derivation: expected a text saying how the tolerances were derived")
    cells = raw.get("cells")
    if not isinstance(cells, dict) or not cells:
        raise ConfigError(f"{path}: cells: expected an object mapping record stems to their metrics, with at "
                          f"least one cell")
    for cell, metrics in cells.items():
        if not cell or "/" in cell or "\0" in cell or cell.startswith("."):
            raise ConfigError(f"{path}: cells.{cell[:80]!r}: not a record name")
        if not isinstance(metrics, dict) or not metrics:
            raise ConfigError(f"{path}: cells.{cell}: expected an object mapping metric names to entries, with at "
                              f"least one metric")
        for metric, entry in metrics.items():
            _check_entry(path, f"cells.{cell}.{metric}", entry)
    return raw


def _non_finite(path: Path) -> dict[str, float]:
    """The metrics of the record file ``path`` whose value is NaN or infinite (nothing when it cannot be read)."""
    try:
        raw = safe_io.read_json(path, error=safe_io.file_error(StoreError))
    except StoreError:
        return {}
    metrics = raw.get("metrics") if isinstance(raw, dict) else None
    if not isinstance(metrics, list):
        return {}
    return {m["name"]: m["value"] for m in metrics
            if isinstance(m, dict) and isinstance(m.get("name"), str) and isinstance(m.get("value"), float)
            and not math.isfinite(m["value"])}


def _check_cell(store: Store, cell: str, tracked: Mapping[str, dict]) -> list[Finding]:
    path = store.record_path(cell)
    rec, problem, non_finite = None, "", {}
    try:
        rec = store.get(cell)
    except StoreError as exc:        # a corrupt record fails the gate, named, instead of passing as absent
        problem, non_finite = str(exc), _non_finite(path)
    out = []
    for metric in sorted(tracked):
        entry = tracked[metric]
        base, tol, direction = float(entry["value"]), float(entry["tolerance"]), entry["direction"]

        def finding(status: str, current: float | None = None, note: str = "") -> Finding:
            return Finding(cell, metric, status, base, current, tol, direction, str(path), note, entry["derived"])

        if metric in non_finite:
            out.append(finding("not finite", non_finite[metric], f"{path}: {metric} is {non_finite[metric]}"))
        elif problem:
            out.append(finding("unreadable", note=problem))
        elif rec is None:
            out.append(finding("missing", note=f"{path}: no such record"))
        else:
            try:
                current = rec.metric(metric).value
            except KeyError:
                out.append(finding("missing", note=f"{path}: the record has no metric {metric}"))
                continue
            worse = current - base if direction == "lower" else base - current
            out.append(finding("regressed" if worse > tol else ("improved" if worse < -tol else "ok"), current))
    return out


def compare(store: Store, baseline_path: Path = DEFAULT_BASELINE,
            subset: Sequence[str] | None = None) -> list[Finding]:
    """One finding per tracked metric of every baseline cell, or of the cells ``subset`` names (record stems);
    a stem of ``subset`` with no baseline entry is one "no baseline" finding."""
    cells = _load_baseline(baseline_path)["cells"]
    findings: list[Finding] = []
    for cell in (sorted(cells) if subset is None else dict.fromkeys(subset)):
        if cell in cells:
            findings.extend(_check_cell(store, cell, cells[cell]))
        else:
            findings.append(Finding(cell, "–", "no baseline", None, None, None, None, str(store.record_path(cell)),
                                    f"{baseline_path} has no entry for {cell}: the baseline must cover every cell "
                                    f"of the gate (`bench regress --update` on a store that holds it)"))
    return findings


def suite_stems(cells: Iterable[Cell]) -> list[str]:
    """The record stems ``cells`` write, named as the runner names them (bench.run.runner: task resolved from
    the method and dataset, the split from the task's default where the cell names none).

    Only a cell that names no split builds its dataset's adapter, which reads no files (a simulated set is
    generated if it is not cached, as running the cell would); every cell of the suites either names its split
    or is on a shipped sample.
    """
    from bench.datasets.registry import datasets
    from bench.methods.registry import methods
    from bench.run.runner import resolve_task
    from bench.tasks import get_task

    stems = []
    for c in cells:
        method_cls, dataset_cls = methods.get(c.method), datasets.get(c.dataset)
        task = resolve_task(method_cls, c.task, dataset_cls)
        split = c.split or dataset_cls().resolve_split(None, get_task(task).default_split)
        stems.append(cell_stem(task, c.dataset, split, method_cls.name, c.seed, preset=c.preset, limit=c.limit,
                               pretrain=c.pretrain)
                     + (stream_suffix(LatencyModel.parse(c.stream).label) if c.stream else ""))
    return stems


def _traits(method: str) -> tuple[bool, bool]:
    """``(seeded, exact_numerics)`` of a registered method; a plugin's method not installed here counts as seeded
    and inexact (the seed spread where there is one, else the looser reproduction tolerance)."""
    from bench.methods.registry import methods

    try:
        cls = methods.get(method)
    except RegistryError:
        return True, False
    return bool(getattr(cls, "seeded", False)), bool(getattr(cls, "exact_numerics", False))


def _reproduction(m: MetricValue, exact: bool) -> tuple[float, str]:
    """The cross-machine reproduction tolerance of ``m`` (bench.report.compare) and which of its terms it is."""
    tol = metric_tolerance(m, exact)
    if exact:
        return tol, f"float64 numerics: {EXACT_RTOL:g} x max(1, |value|)"
    half_ci = 0.0 if m.ci_low is None or m.ci_high is None else (m.ci_high - m.ci_low) / 2
    term = ("half the 95% CI width" if tol == half_ci else
            f"{TRAINED_RTOL:g} x |value|" if tol == TRAINED_RTOL * abs(m.value) else f"{TRAINED_ATOL:g}")
    return tol, f"trained or float32 numerics: {term} (half CI {half_ci:.2g})"


def _seed_free(stem: str, seed: int) -> str:
    """``stem`` with its seed (the fifth part, bench.run.store.cell_stem) as ``seed*``: the same cell at every
    seed maps to one name. A stem not named that way stands for itself."""
    parts = stem.split("__")
    if len(parts) < 5 or parts[4] != f"seed{seed}":
        return stem
    return "__".join(parts[:4] + ["seed*"] + parts[5:])


def _entry(m: MetricValue, seeded: bool, exact: bool, runs: Mapping[int, RunRecord], left_out: str) -> dict:
    values = {}
    for seed, rec in sorted(runs.items()):
        try:
            values[seed] = rec.metric(m.name).value
        except KeyError:
            continue
    if seeded and len(values) > 1:
        sd, spread = statistics.stdev(values.values()), max(values.values()) - min(values.values())
        floor = max(TRAINED_ATOL, metric_tolerance(m, exact=True))
        terms = {f"{SD_FACTOR:g} x sd": SD_FACTOR * sd, "range": spread, "floor": floor}
        rule = max(terms, key=terms.__getitem__)
        derived = (f"{rule} over seeds {','.join(map(str, values))} (sd {sd:.2g}, range {spread:.2g}, "
                   f"floor {floor:.2g}){left_out}")
        return {"value": m.value, "direction": m.direction, "tolerance": terms[rule], "derived": derived,
                "seeds": list(values)}
    tol, how = _reproduction(m, exact)
    why = "one seed only" if seeded else "deterministic method (output does not depend on the seed)"
    return {"value": m.value, "direction": m.direction, "tolerance": tol,
            "derived": f"{why}: cross-machine reproduction tolerance, {how}{left_out if seeded else ''}",
            "seeds": [0]}


def update_baseline(store: Store, baseline_path: Path = DEFAULT_BASELINE) -> int:
    """Rewrite the baseline from the store's seed-0 records (module docstring); returns the number of tracked
    metrics."""
    groups: dict[str, dict[int, RunRecord]] = {}
    stems: dict[str, str] = {}
    for path, rec in store.records():
        name = _seed_free(path.stem, rec.key.seed)
        groups.setdefault(name, {})[rec.key.seed] = rec
        if rec.key.seed == 0:
            stems[name] = path.stem
    cells: dict[str, dict] = {}
    for name, stem in stems.items():
        rec = groups[name][0]
        same = {s: r for s, r in groups[name].items()
                if all(getattr(r.key, k) == getattr(rec.key, k) for k in IDENTITY_FIELDS if k != "seed")}
        other = sorted(set(groups[name]) - set(same))
        left_out = f"; seed(s) {','.join(map(str, other))} left out: another key than seed 0's" if other else ""
        seeded, exact = _traits(rec.key.method)
        cells[stem] = {m.name: _entry(m, seeded, exact, same, left_out) for m in rec.metrics}
    if not cells:
        raise ConfigError(f"store {store.root} holds no seed-0 records; run a suite before `bench regress --update`")
    data = json.dumps({"schema_version": SCHEMA_VERSION, "derivation": DERIVATION, "cells": cells},
                      indent=2, sort_keys=True, allow_nan=False) + "\n"
    atomic_write_bytes(baseline_path, data.encode())
    return sum(len(v) for v in cells.values())
