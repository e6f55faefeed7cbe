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
    assert set(first) == {"README.md", "index.html", "fusion__aistpp.csv", "plots/fusion__aistpp__mpjpe_vs_delay.png",
                          "plots/fusion__aistpp__primary_vs_latency.png"}
    text = first["README.md"].decode()
    assert "| 1 | hold-last |" in text or "| 1 | ekf |" in text
    assert "Reported in the papers (fusion)" in text and "paper 001 (D-LSAM), Table 2" in text
    assert "| real" in text and "records/fusion__aistpp__all__ekf__seed0.json" in text


def test_rows_made_from_uncommitted_code_say_so(filled, tmp_path):
    for stem, dirty in (("fusion__aistpp__all__ekf__seed0", True), ("fusion__aistpp__all__hold-last__seed0", False)):
        rec = filled.get(stem)
        filled.write_record(stem, replace(rec, provenance={**rec.provenance, "git_dirty": dirty}))
    build(filled, tmp_path)
    rows = {line.split(" | ")[1]: line for line in (tmp_path / "README.md").read_text().splitlines()
            if line.startswith("| 1 |") or line.startswith("| 2 |")}
    assert "| real; made from uncommitted code |" in rows["ekf"]
    assert "| real |" in rows["hold-last"]


def test_leaderboard_ranks_by_primary_metric(filled, tmp_path):
    build(filled, tmp_path)
    rows = [line for line in (tmp_path / "README.md").read_text().splitlines() if line.startswith("| 1 |")]
    best = min(("hold-last", "ekf"), key=lambda m: filled.get(f"fusion__aistpp__all__{m}__seed0").metric("mpjpe@100ms").value)
    assert rows[0].startswith(f"| 1 | {best} |")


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
    baseline.write_text(json.dumps({"schema_version": 1, "cells": {"c": {"m": {"value": 1}}}}))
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
    row = next(line for line in text.splitlines() if line.startswith("| 1 | mc-hrnet-am |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[2:9] == ["1.65", "0.59", "256x192", "1.54", "0.64", f"{1.65 / 28.5:.3f} / {0.59 / 15.3:.3f}",
                          f"{1.54 / 28.52:.3f} / {0.64 / 15.30:.3f}"]
    assert (tmp_path / "keypoints2d__model-complexity.csv").is_file()
    assert any("| ekf ← aistpp-sim |" in line and "real; pre-trained on synthetic" in line
               for line in text.splitlines())
    assert "| ekf [crossmodal] |" in text and "| ekf [all] |" not in text   # the task's default split is not named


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
