"""Compare two run records, or two stores cell by cell: per-metric differences, and for the ranked metrics a
paired test.

Where both records keep per-unit scores of a metric (the ranked metrics; :class:`bench.core.types.UnitScores`)
over the same units, the difference gets a paired bootstrap 95% CI (both records' statistics on the same unit
resamples) and a sign-flip permutation p-value over the units (:mod:`bench.report.ranking`, the test the
leaderboard ranks with). Elsewhere only whether the two CIs overlap is shown: overlapping 95% intervals do not
prove two results equal, and disjoint ones are a conservative sign of a real difference (roughly p < 0.006 for
two independent normal estimates); that column says which, nothing more.

``check_paths`` asks a narrower question: did B reproduce A? Cell by cell, the two keys must be the same cell
(dataset revision, method version and config, protocol, seed) and every metric must agree within its
tolerance (:func:`tolerance`), which depends on the method's numerics:

- exact numerics (``Method.exact_numerics``: float64, no iterative optimiser; filters, references, DTW, the
  mean pose): ``1e-9 x max(1, |value|)``. On the same machine the numbers are identical; on another CPU only
  the rounding of SIMD kernels differs.
- trained or float32 methods: ``max(half the committed 95% CI width, 2% of |value|, 1e-6)``. A model trained on
  another CPU is another draw of the training noise: it counts as reproduced when it lands within half the
  committed interval (or 2% where the interval is narrower).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bench.core.errors import ConfigError
from bench.report.ranking import compare_rows, row_stats
from bench.run.store import Store, read_record
from bench.core.types import RunRecord

__all__ = ["Difference", "CellCheck", "compare_records", "compare_paths", "check_paths", "tolerance", "metric_tolerance",
           "IDENTITY_FIELDS", "EXACT_RTOL", "TRAINED_RTOL", "TRAINED_ATOL"]

EXACT_RTOL = 1e-9
TRAINED_RTOL = 0.02
TRAINED_ATOL = 1e-6
# key entries that say what a run is; provenance and timings may differ between two runs of one cell
IDENTITY_FIELDS = ("task", "dataset", "dataset_revision", "split", "method", "method_version", "config_hash",
                   "seed", "protocol_hash", "inputs_hash", "limit", "preset", "pretrain", "checkpoint")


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
    paired_ci_low: float | None = None    # paired bootstrap 95% CI of b - a (metrics with per-unit scores)
    paired_ci_high: float | None = None
    p_value: float | None = None          # sign-flip permutation test over the shared units
    paired_units: int = 0
    test: str = ""                        # which test, or why there is none


def _load(path: Path) -> dict[str, RunRecord]:
    if path.is_dir():
        store = Store(path)
        recs = {p.stem: r for p, r in store.records()}
        if not recs:
            raise ConfigError(f"{path}: no run records (expected a store with records/*.json)")
        return recs
    if not path.is_file():
        raise ConfigError(f"{path}: no such record or store")
    return {path.stem: read_record(path)}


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
        paired: dict = {}
        if x.per_unit is not None and y.per_unit is not None:
            c = compare_rows(row_stats([x], [a.key.seed]), row_stats([y], [b.key.seed]))
            how = ("exact sign-flip test" if c.exact else "sign-flip test, random patterns")
            paired = dict(paired_ci_low=c.ci_low, paired_ci_high=c.ci_high, p_value=c.p_value,
                          paired_units=c.units, test=c.why_not or f"{how} over {c.units} {x.unit_of_analysis}s")
        out.append(Difference(cell, name, x.value, y.value, delta, better, overlap, x.unit, **paired))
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


def _exact_numerics(method: str) -> bool:
    from bench.core.errors import RegistryError
    from bench.methods.registry import methods

    try:
        return bool(getattr(methods.get(method), "exact_numerics", False))
    except RegistryError:       # a plugin's method that is not installed here: the looser tolerance
        return False


def tolerance(record: RunRecord, metric: str) -> float:
    """How far ``metric`` of a reproduction of ``record`` may be from the record's value (module docstring)."""
    m = next(x for x in record.metrics if x.name == metric)
    return metric_tolerance(m, _exact_numerics(record.key.method))


def metric_tolerance(m, exact: bool) -> float:
    """The reproduction tolerance of one metric value ``m``: relative 1e-9 for exact numerics, else the larger of
    half its 95% CI, 2% of the value and 1e-6 (module docstring)."""
    if exact:
        return EXACT_RTOL * max(1.0, abs(m.value))
    half_ci = 0.0 if m.ci_low is None or m.ci_high is None else (m.ci_high - m.ci_low) / 2
    return max(half_ci, TRAINED_RTOL * abs(m.value), TRAINED_ATOL)


@dataclass(frozen=True, slots=True)
class CellCheck:
    cell: str
    status: str                  # "identical", "within tolerance", "differs", "other key", "missing"
    detail: str

    @property
    def ok(self) -> bool:
        return self.status in ("identical", "within tolerance")


def _check(cell: str, a: RunRecord, b: RunRecord) -> CellCheck:
    changed = [k for k in IDENTITY_FIELDS if getattr(a.key, k) != getattr(b.key, k)]
    if changed:
        return CellCheck(cell, "other key", "; ".join(f"{k} {getattr(a.key, k)} -> {getattr(b.key, k)}"
                                                      for k in changed))
    bm = {m.name: m for m in b.metrics}
    missing = [m.name for m in a.metrics if m.name not in bm]
    if missing:
        return CellCheck(cell, "differs", f"no {', '.join(missing)} in B")
    worst, beyond = 0.0, []
    exact = _exact_numerics(a.key.method)
    for m in a.metrics:
        delta, tol = abs(bm[m.name].value - m.value), metric_tolerance(m, exact)
        if not delta <= tol:      # NaN on either side fails
            beyond.append(f"{m.name} {m.value:.6g} -> {bm[m.name].value:.6g} (tolerance {tol:.2g})")
        worst = max(worst, delta / tol if tol else (0.0 if delta == 0 else float("inf")))
    n = len(a.metrics)
    if beyond:
        return CellCheck(cell, "differs", "; ".join(beyond))
    if all(bm[m.name].value == m.value for m in a.metrics):
        return CellCheck(cell, "identical", f"{n} metrics bit for bit")
    return CellCheck(cell, "within tolerance", f"{n} metrics, largest difference {worst:.2g} of its tolerance")


def check_paths(a: Path, b: Path) -> list[CellCheck]:
    """Whether each cell of B reproduces the same cell of A (A: the reference, e.g. the committed store).

    Cells only A holds are not listed; a cell only B holds is "missing" (A has nothing to reproduce)."""
    ra, rb = _load(a), _load(b)
    return [_check(cell, ra[cell], rb[cell]) if cell in ra else CellCheck(cell, "missing", f"not in {a}")
            for cell in sorted(rb)]
