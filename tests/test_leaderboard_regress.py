import json
from dataclasses import replace
from pathlib import Path

import pytest

from bench.cli import main
from bench.core.types import PretrainKey
from bench.report.leaderboard import build
from bench.report.regress import compare, update_baseline
from bench.run.store import record_from_json
from bench.run.runner import run_cell


@pytest.fixture
def filled(store):
    run_cell("hold-last", "aistpp", store=store)
    run_cell("ekf", "aistpp", store=store)
    return store


def test_leaderboard_is_byte_identical_when_regenerated(filled, tmp_path):
    out = tmp_path / "lb"
    first = {str(p.relative_to(out)): p.read_bytes() for p in build(filled, out)}
    second = {str(p.relative_to(out)): p.read_bytes() for p in build(filled, out)}
    assert first == second
    assert set(first) == {"README.md", "index.html", "fusion__aistpp__all.csv", "plots/fusion__aistpp__mpjpe_vs_delay.png",
                          "plots/fusion__aistpp__primary_vs_latency.png"}
    text = first["README.md"].decode()
    # the shipped AIST++ sample is one recording: its rows are shown, not ranked
    assert "| too few units to rank (1 episode) | hold-last |" in text
    assert "Reported in the papers (fusion)" in text and "paper 001 (D-LSAM), Table 2" in text
    assert "| real" in text and "records/fusion__aistpp__all__ekf__seed0.json" in text


def test_rows_made_from_uncommitted_code_say_so(filled, tmp_path):
    for stem, dirty in (("fusion__aistpp__all__ekf__seed0", True), ("fusion__aistpp__all__hold-last__seed0", False)):
        rec = filled.get(stem)
        filled.write_record(stem, replace(rec, provenance={**rec.provenance, "git_dirty": dirty}))
    build(filled, tmp_path)
    rows = {line.split(" | ")[1]: line for line in (tmp_path / "README.md").read_text().splitlines()
            if line.startswith("| too few units to rank")}
    assert "| real; made from uncommitted code |" in rows["ekf"]
    assert "| real |" in rows["hold-last"]


def _with_units(rec, method: str, values, seed: int = 0):
    """``rec`` as a run of ``method`` whose mpjpe@100ms has per-episode scores ``values`` (on shared resamples)."""
    import numpy as np

    from bench.metrics.bootstrap import bootstrap_mean_units

    v = np.asarray(values, dtype=float)
    ids = [f"ep{i:02d}" for i in range(v.size)]
    lo, hi, units = bootstrap_mean_units(ids, v, np.ones_like(v), seed=0, resamples=300)
    metrics = tuple(replace(m, value=float(v.mean()), n=v.size, ci_low=lo, ci_high=hi, per_unit=units,
                            unit_of_analysis="episode") if m.name == "mpjpe@100ms" else m for m in rec.metrics)
    return replace(rec, key=replace(rec.key, method=method, seed=seed), metrics=metrics)


def test_leaderboard_ranks_by_paired_tests_with_tie_groups(filled, tmp_path, capsys):
    """Rows a paired test does not separate share a rank ("2="), explained under the table; rows are ranked
    within their split only, and the terminal print names the split."""
    import numpy as np

    base = filled.get("fusion__aistpp__all__ekf__seed0")
    rng = np.random.default_rng(1)
    truth = 0.05 + 0.01 * rng.random(8)
    for f in filled.root.glob("records/*.json"):
        f.unlink()
    filled.write_record("fusion__aistpp__all__hold-last__seed0", _with_units(base, "hold-last", truth))
    filled.write_record("fusion__aistpp__all__ekf__seed0", _with_units(base, "ekf", truth + 0.02))
    filled.write_record("fusion__aistpp__all__ekf-ca__seed0",
                        _with_units(base, "ekf-ca", truth + 0.02 + rng.normal(0, 0.002, 8)))
    other = _with_units(base, "ekf", truth - 0.03)
    filled.write_record("fusion__aistpp__crossmodal__ekf__seed0", replace(other, key=replace(other.key, split="crossmodal")))
    build(filled, tmp_path)
    text = (tmp_path / "README.md").read_text()
    section = text[text.index("### fusion on aistpp, split all"):text.index("### fusion on aistpp, split crossmodal")]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert [r.split(" | ")[:2] for r in rows] == [["| 1", "hold-last"], ["| 2=", "ekf"], ["| 2=", "ekf-ca"]]
    assert "Rank 2=: ekf and ekf-ca (p = " in section and "are not separated" in section
    assert "below the floor" in rows[1] and "floor (hold-last)" in rows[0]
    assert main(["leaderboard", "--store", str(filled.root), "--print"]) == 0
    out = capsys.readouterr().out
    assert "fusion on aistpp, split all" in out and "fusion on aistpp, split crossmodal" in out


def test_regress_passes_on_same_store_and_fails_on_a_worse_record(filled, tmp_path):
    baseline = tmp_path / "baseline.json"
    n = update_baseline(filled, baseline)
    assert n == 12
    assert not any(f.failed for f in compare(filled, baseline))
    assert main(["regress", "--store", str(filled.root), "--baseline", str(baseline)]) == 0

    path = filled.record_path("fusion__aistpp__all__ekf__seed0")
    rec = record_from_json(path.read_text(), path)
    worse = tuple(replace(m, value=m.value * 1.5) if m.name == "mpjpe@100ms" else m for m in rec.metrics)
    filled.write_record(path.stem, replace(rec, metrics=worse))
    findings = compare(filled, baseline)
    assert [(f.cell, f.metric) for f in findings if f.failed] == [("fusion__aistpp__all__ekf__seed0", "mpjpe@100ms")]
    assert main(["regress", "--store", str(filled.root), "--baseline", str(baseline)]) == 1


def test_regress_fails_on_a_missing_cell_and_bad_baseline(filled, tmp_path):
    baseline = tmp_path / "baseline.json"
    update_baseline(filled, baseline)
    filled.record_path("fusion__aistpp__all__ekf__seed0").unlink()
    assert any(f.status == "missing" for f in compare(filled, baseline))
    baseline.write_text(json.dumps({"schema_version": 2, "derivation": "by hand", "cells": {"c": {"m": {"value": 1}}}}))
    assert main(["regress", "--store", str(filled.root), "--baseline", str(baseline)]) == 2


def test_committed_leaderboards_are_what_the_committed_store_regenerates(tmp_path):
    import shutil

    from bench.run.store import DEFAULT_STORE, Store

    committed = DEFAULT_STORE.parent
    shutil.copytree(DEFAULT_STORE, tmp_path / DEFAULT_STORE.name)   # same relative links as the committed files
    shutil.copytree(committed / "analysis", tmp_path / "analysis")  # linked from the fusion section when present
    written = build(Store(tmp_path / DEFAULT_STORE.name), tmp_path)
    expected = ({p.name for p in committed.glob("*__*.csv")} | {"README.md", "index.html"}
                | {f"plots/{p.name}" for p in (committed / "plots").glob("*.png")})
    assert {str(p.relative_to(tmp_path)) for p in written} == expected
    for name in expected:
        assert (committed / name).read_bytes() == (tmp_path / name).read_bytes(), \
            f"leaderboards/{name} is stale: run `bench leaderboard`"


def test_complexity_table_and_pretrained_rows_come_from_the_records(filled, tmp_path):
    """Params/FLOPs of the paper configs (stored per record) beside paper 000's claims, with ratios to HRNet-W32;
    a pre-trained run is its own row, labelled with its pre-training set."""
    base = filled.get("fusion__aistpp__all__ekf__seed0")
    for method, params, flops in (("hrnet-w32", 28.5e6, 15.3e9), ("mc-hrnet-am", 1.65e6, 0.59e9)):
        rec = replace(base, key=replace(base.key, method=method, task="keypoints2d"), complexity={
            "params": 1.0, "flops": 2.0, "params_paper_config@256x192": params, "flops_paper_config@256x192": flops})
        filled.write_record(f"keypoints2d__aistpp__all__{method}__seed0", rec)
    pre = replace(base, key=replace(base.key, pretrain=PretrainKey("aistpp-sim", "x", "all episodes", True)))
    filled.write_record("fusion__aistpp__all__ekf__seed0__pre-aistpp-sim", pre)
    other_split = replace(base, key=replace(base.key, split="crossmodal"))
    filled.write_record("fusion__aistpp__crossmodal__ekf__seed0", other_split)
    build(filled, tmp_path)
    text = (tmp_path / "README.md").read_text()
    assert "### keypoints2d on model complexity" in text
    row = next(line for line in text.splitlines() if line.startswith("| mc-hrnet-am |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    # the evaluated model (its own params / FLOPs) apart from the paper config (counted, untrained)
    assert cells[1:3] == ["0.000", "0.0000"]
    assert cells[4:11] == ["1.65", "0.59", "256x192", "1.54", "0.64", f"{1.65 / 28.5:.3f} / {0.59 / 15.3:.3f}",
                           f"{1.54 / 28.52:.3f} / {0.64 / 15.30:.3f}"]
    assert (tmp_path / "keypoints2d__model-complexity.csv").is_file()
    assert any("| ekf ← aistpp-sim |" in line and "real; pre-trained on synthetic" in line
               for line in text.splitlines())
    assert "### fusion on aistpp, split crossmodal" in text and "### fusion on aistpp, split all" in text


def test_the_sensor_sweep_is_linked_only_where_it_was_written(filled, tmp_path):
    build(filled, tmp_path / "a")
    assert "fusion_sensors.png" not in (tmp_path / "a" / "README.md").read_text()
    (tmp_path / "b" / "analysis").mkdir(parents=True)
    (tmp_path / "b" / "analysis" / "fusion_sensors.png").write_bytes(b"png")
    build(filled, tmp_path / "b")
    assert "![fusion sensor sweep](analysis/fusion_sensors.png)" in (tmp_path / "b" / "README.md").read_text()


def test_published_records_come_from_committed_code():
    """Every committed record (or, for a re-scored one, the run that made its predictions) has git_dirty false;
    a dirty one would have to be marked in its row, which the committed leaderboards would then show."""
    from bench.report.leaderboard import _made_dirty
    from bench.run.store import Store

    store = Store(Path(__file__).resolve().parents[1] / "leaderboards" / "results")
    dirty = [p.name for p, r in store.records() if _made_dirty(r.provenance)]
    readme = (store.root.parent / "README.md").read_text()
    assert readme.count("made from uncommitted code") - 1 == len(dirty), dirty    # the intro names the mark once
    assert dirty == [], f"published records made from uncommitted code: {dirty}"


def test_every_latency_shown_names_its_protocol(filled, tmp_path):
    """The leaderboard says under each table how its latency column was measured, in the words `bench run` uses
    for the same record."""
    from bench.run.store import latency_protocol

    build(filled, tmp_path)
    text = (tmp_path / "README.md").read_text()
    rec = filled.get("fusion__aistpp__all__ekf__seed0")
    note = f"latency: {latency_protocol(rec.latency)}"
    assert note in text and "batch 1" in note and f"{rec.latency.warmup} warm-up calls" in note
    import html

    assert html.escape(note) in (tmp_path / "index.html").read_text()


def test_a_leaderboard_build_reads_each_record_once(tmp_path, monkeypatch):
    """`bench leaderboard` parses every record file once per build (tables, complexity, plots and the page all
    come from the one parse), and a record replaced on disk is parsed again."""
    import shutil

    from bench.run import store as store_mod
    from bench.run.store import DEFAULT_STORE, Store

    shutil.copytree(DEFAULT_STORE, tmp_path / "store")
    reads: list[str] = []
    real = store_mod.read_record
    monkeypatch.setattr(store_mod, "read_record", lambda p: reads.append(Path(p).name) or real(p))
    store = Store(tmp_path / "store")
    build(store, tmp_path / "out")
    names = sorted(p.name for p in store.records_dir.glob("*.json"))
    assert sorted(reads) == names, "each record parsed exactly once"
    target = store.records_dir / names[0]
    data = target.read_bytes()
    target.unlink()
    target.write_bytes(data)                    # a new file (new inode) with the same name
    reads.clear()
    store.records()
    assert reads == [names[0]]


def test_the_leaderboard_states_each_cells_run_time_from_its_record(filled, tmp_path):
    build(filled, tmp_path)
    text = (tmp_path / "README.md").read_text()
    section = text[text.index("## Time per cell"):]
    recs = filled.records()
    for path, rec in recs:
        assert f"| {path.stem} | {rec.provenance['wall_time_s']:,.1f} |" in section
    total = sum(r.provenance["wall_time_s"] for _, r in recs)
    assert f"{len(recs)} cells, {total / 60:,.1f} minutes in all" in section


def test_a_rescored_cell_states_the_run_time_of_the_run_that_predicted(filled, tmp_path):
    """Rescoring takes seconds; the table keeps the time of the run whose predictions the record scores."""
    import dataclasses

    from bench.run.store import Store

    path, rec = filled.records()[0]
    run = dict(rec.provenance)
    rescored = dataclasses.replace(rec, provenance={**run, "wall_time_s": 991.0, "rescored_from_protocol": "old",
                                                    "inference_provenance": {**run, "wall_time_s": 992.0,
                                                    "inference_provenance": run}})
    filled.write_record(path.stem, rescored)
    build(Store(filled.root), tmp_path)
    section = (tmp_path / "README.md").read_text().split("## Time per cell")[1]
    assert f"| {path.stem} | {run['wall_time_s']:,.1f} |" in section
    assert "991.0" not in section and "992.0" not in section


def test_bench_compare_prints_the_paired_difference_its_ci_and_p(filled, tmp_path, capsys):
    import numpy as np

    base = filled.get("fusion__aistpp__all__ekf__seed0")
    truth = 0.05 + 0.01 * np.random.default_rng(2).random(8)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    filled.write_record("fusion__aistpp__all__hold-last__seed0", _with_units(base, "hold-last", truth))
    filled.write_record("fusion__aistpp__all__ekf__seed0", _with_units(base, "ekf", truth + 0.01))
    a.write_bytes(filled.record_path("fusion__aistpp__all__hold-last__seed0").read_bytes())
    b.write_bytes(filled.record_path("fusion__aistpp__all__ekf__seed0").read_bytes())
    assert main(["compare", str(a), str(b), "--json"]) == 0
    rows = {d["metric"]: d for d in json.loads(capsys.readouterr().out)}
    m = rows["mpjpe@100ms"]
    assert m["delta"] == pytest.approx(0.01) and m["paired_ci_low"] == pytest.approx(0.01)
    assert m["p_value"] == pytest.approx(2 / 256) and "exact sign-flip test over 8 episodes" == m["test"]
    assert rows["mpjpe@400ms"]["p_value"] is None          # no per-unit scores kept: only the CI overlap
    assert main(["compare", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert "paired 95% CI of B - A" in out and "0.0078" in out


def test_a_limited_run_is_its_own_row(filled, tmp_path):
    """A --limit run scores fewer episodes: it never pools with the full cell's seeds."""
    run_cell("hold-last", "aistpp-sim", store=filled, limit=2)
    run_cell("hold-last", "aistpp-sim", store=filled)
    build(filled, tmp_path)
    text = (tmp_path / "README.md").read_text()
    assert "| hold-last (first 2 episodes per fold) |" in text and "0 (seed-independent) | 2 |" in text
