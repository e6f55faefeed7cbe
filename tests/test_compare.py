from dataclasses import replace

import pytest

from bench.cli import main
from bench.report.compare import compare_paths, compare_records
from bench.core.errors import ConfigError
from bench.run.runner import run_cell


def test_compare_two_records_and_two_stores(tmp_path, capsys):
    from bench.run.store import Store

    a, b = Store(tmp_path / "a"), Store(tmp_path / "b")
    ra = run_cell("hold-last", "aistpp", store=a)
    rb = run_cell("ekf", "aistpp", store=a)
    diffs = compare_records(ra.record, rb.record)
    d100 = next(d for d in diffs if d.metric == "mpjpe@100ms")
    assert d100.delta == pytest.approx(rb.record.metric("mpjpe@100ms").value - ra.record.metric("mpjpe@100ms").value)
    assert d100.better == "a"                       # lower MPJPE is better: hold-last
    d400 = next(d for d in diffs if d.metric == "mpjpe@400ms")
    assert d400.ci_overlap is False                  # 0.066 vs 0.128 with tight CIs
    same = compare_records(ra.record, ra.record)
    assert all(d.better == "same" and d.ci_overlap for d in same)

    run_cell("hold-last", "aistpp", store=b)
    rec = b.get("fusion__aistpp__all__hold-last__seed0")
    b.write_record("fusion__aistpp__all__hold-last__seed0",
                   replace(rec, metrics=tuple(replace(m, value=m.value + 1, ci_low=m.ci_low + 1, ci_high=m.ci_high + 1)
                                              for m in rec.metrics)))
    store_diffs = compare_paths(a.root, b.root)
    assert {d.cell for d in store_diffs} == {"fusion__aistpp__all__hold-last__seed0"}
    assert all(d.delta == pytest.approx(1.0) and d.better == "a" and d.ci_overlap is False for d in store_diffs)
    assert main(["compare", str(ra.path), str(rb.path)]) == 0
    assert "disjoint" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="no such record"):
        compare_paths(tmp_path / "nope.json", ra.path)


def _shifted(rec, delta=0.0, **key):
    return replace(rec, key=replace(rec.key, **key), metrics=tuple(replace(m, value=m.value + delta) for m in rec.metrics))


def test_check_reproduction_cell_by_cell(tmp_path, capsys):
    from bench.report.compare import EXACT_RTOL, check_paths, tolerance
    from bench.run.store import Store

    a, b = Store(tmp_path / "a"), Store(tmp_path / "b")
    run_cell("hold-last", "aistpp", store=a)
    run_cell("hold-last", "aistpp", store=b)                  # the same cell again: identical
    stem = "fusion__aistpp__all__hold-last__seed0"
    (c,) = check_paths(a.root, b.root)
    assert c.ok and c.status == "identical"
    assert main(["compare", str(a.root), str(b.root), "--check"]) == 0
    assert "reproduced" in capsys.readouterr().out

    rec = a.get(stem)
    assert tolerance(rec, "mpjpe@100ms") == EXACT_RTOL            # hold-last: exact numerics
    b.write_record(stem, _shifted(rec, 1e-12))                     # rounding-sized: within tolerance
    assert check_paths(a.root, b.root)[0].status == "within tolerance"
    b.write_record(stem, _shifted(rec, 1e-6))                      # beyond what rounding explains
    (c,) = check_paths(a.root, b.root)
    assert c.status == "differs" and "mpjpe@100ms" in c.detail
    assert main(["compare", str(a.root), str(b.root), "--check"]) == 1
    assert "NOT reproduced" in capsys.readouterr().out
    b.write_record(stem, _shifted(rec, dataset_revision="000000000000"))   # another cell, not a reproduction
    assert check_paths(a.root, b.root)[0].status == "other key"
    run_cell("ekf", "aistpp", store=b)                              # only B has it: nothing to reproduce
    assert {c.cell: c.status for c in check_paths(a.root, b.root)}["fusion__aistpp__all__ekf__seed0"] == "missing"


def test_trained_methods_get_the_statistical_tolerance(tmp_path):
    from bench.report.compare import TRAINED_RTOL, tolerance
    from bench.run.store import Store

    s = Store(tmp_path / "s")
    rec = run_cell("hold-last", "aistpp", store=s).record
    trained = replace(rec, key=replace(rec.key, method="dlsam-m4"))     # dlsam-m4 is trained by SGD
    m = trained.metric("mpjpe@100ms")
    assert tolerance(trained, m.name) == pytest.approx(max((m.ci_high - m.ci_low) / 2, TRAINED_RTOL * m.value))
