from dataclasses import replace

import pytest

from bench.cli import main
from bench.compare import compare_paths, compare_records
from bench.errors import ConfigError
from bench.runner import run_cell


def test_compare_two_records_and_two_stores(tmp_path, capsys):
    from bench.results import Store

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
