"""Grids, resume after SIGKILL, concurrent writers, re-scoring without inference."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.run.grid import expand, run_grid
from bench.run.store import Store
from bench.run.runner import rescore, run_cell

BENCH = Path(sys.executable).with_name("bench")


def _values(store: Store) -> dict:
    return {p.name: [(m.name, m.value, m.ci_low, m.ci_high) for m in r.metrics] for p, r in store.records()}


def _all_records_parse(store: Store) -> int:
    n = 0
    for path in store.records_dir.glob("*.json"):
        json.loads(path.read_text())  # raises on a partial file
        n += 1
    return n


def test_local_pool_matches_sequential(tmp_path):
    """Bit-identical by promise: the same machine and inputs, methods with exact numerics (hold-last, ekf), in
    other processes; across machines `bench compare --check` applies its tolerances instead."""
    cells = expand(["hold-last", "ekf"], ["aistpp"], seeds=[0, 1])
    seq, par = Store(tmp_path / "seq"), Store(tmp_path / "par")
    a = run_grid(cells, store=seq, workers=1)
    b = run_grid(cells, store=par, workers=2)
    assert [o.status for o in a] == [o.status for o in b] == ["ran"] * 4
    assert _values(seq) == _values(par)
    assert [o.status for o in run_grid(cells, store=par, workers=2)] == ["skipped"] * 4


def test_ray_executor_gives_the_same_records(tmp_path, monkeypatch):
    """Bit-identical by promise, as above: one machine, exact-numerics methods, Ray worker processes."""
    ray = pytest.importorskip("ray")
    monkeypatch.setenv("RAY_TMPDIR", "/tmp")
    cells = expand(["hold-last", "ekf"], ["aistpp"], seeds=[0])
    seq, distributed = Store(tmp_path / "seq"), Store(tmp_path / "ray")
    run_grid(cells, store=seq, workers=1)
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)   # never another cluster
    try:
        outcomes = run_grid(cells, store=distributed, executor="ray")
    finally:
        ray.shutdown()
    assert [o.status for o in outcomes] == ["ran", "ran"]
    assert _values(seq) == _values(distributed)


def test_ray_without_an_address_starts_its_own_cluster_whatever_ray_state_is_left(tmp_path, monkeypatch):
    """Another Ray user's cluster address in the environment (here one nobody listens on) is not joined: a grid
    without --address starts a private local cluster."""
    pytest.importorskip("ray")
    monkeypatch.setenv("RAY_TMPDIR", "/tmp")
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:9")
    outcomes = run_grid(expand(["hold-last"], ["aistpp"]), store=Store(tmp_path / "s"), executor="ray", workers=1)
    assert [o.status for o in outcomes] == ["ran"]


def test_keep_going_records_failures_and_continues(tmp_path):
    cells = expand(["hold-last"], ["aistpp"], split="nope") + expand(["ekf"], ["aistpp"])
    store = Store(tmp_path / "s")
    with pytest.raises(Exception, match="--keep-going"):
        run_grid(cells, store=store, workers=1)
    outcomes = run_grid(cells, store=store, workers=1, keep_going=True)
    assert [o.status for o in outcomes] == ["failed", "ran"]
    (note,) = (store.root / "failures").glob("*.json")
    assert "has no split 'nope'" in json.loads(note.read_text())["error"]


def test_sigkill_mid_grid_then_resume_runs_only_the_missing_cells(tmp_path):
    store = Store(tmp_path / "s")
    args = [str(BENCH), "grid", "--methods", "ekf", "--datasets", "aistpp", "--seeds", "0,1,2,3,4,5",
            "--workers", "1", "--store", str(store.root)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and _count(store) < 2:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = {p.name: p.stat().st_mtime_ns for p in store.records_dir.glob("*.json")}
    assert 2 <= len(done_before) < 6, "the kill should land part-way through the grid"
    assert _all_records_parse(store) == len(done_before)           # nothing partial or corrupt

    out = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert f"{6 - len(done_before)} ran, {len(done_before)} skipped" in out.stdout
    after = {p.name: p.stat().st_mtime_ns for p in store.records_dir.glob("*.json")}
    assert len(after) == 6 and all(after[n] == t for n, t in done_before.items())   # untouched
    assert not list(store.records_dir.glob(".*.tmp"))                               # orphans cleared
    for _, rec in store.records():
        assert len(store.load_predictions(rec)) == 2


def _count(store: Store) -> int:
    return len(list(store.records_dir.glob("*.json"))) if store.records_dir.is_dir() else 0


def test_two_processes_writing_one_store_lose_nothing(tmp_path):
    store = tmp_path / "s"
    cmds = [[str(BENCH), "run", m, "aistpp", "--store", str(store), "--seed", str(s)]
            for m, s in (("ekf", 0), ("hold-last", 0), ("ekf", 0), ("hold-last", 1))]
    procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for c in cmds]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    s = Store(store)
    assert _all_records_parse(s) == 3
    assert sorted(p.name for p, _ in s.records()) == [
        "fusion__aistpp__all__ekf__seed0.json", "fusion__aistpp__all__hold-last__seed0.json",
        "fusion__aistpp__all__hold-last__seed1.json"]
    # the duplicated cell ran once: the second process waited on the cell lock, then found the record
    assert sum("skipped" in o for o, _ in outs) == 1


def test_rescore_uses_stored_predictions_and_calls_no_method_code(tmp_path, monkeypatch):
    from dataclasses import replace

    from bench.methods.ekf import EKF
    from bench.tasks.fusion import FusionTask

    store = Store(tmp_path / "s")
    res = run_cell("ekf", "aistpp", store=store)
    tampered = replace(res.record, metrics=tuple(replace(m, value=9.9) for m in res.record.metrics))
    store.write_record(res.path.stem, tampered)

    def boom(*a, **k):
        raise AssertionError("method code ran during rescore")

    monkeypatch.setattr(EKF, "predict", boom)
    monkeypatch.setattr(EKF, "fit", boom)
    monkeypatch.setattr(EKF, "latency_step", boom)
    again = rescore(res.path, store)
    assert [m.value for m in again.record.metrics] == [m.value for m in res.record.metrics]

    # a new metric protocol: only the root-relative variant, under a new protocol hash
    monkeypatch.setattr(FusionTask, "_VARIANTS", (("mpjpe", "all", True),))
    monkeypatch.setattr(FusionTask, "protocol_hash", lambda self: "new-protocol")
    new = rescore(res.path, store)
    assert [m.name for m in new.record.metrics] == ["mpjpe@100ms", "mpjpe@400ms"]
    assert new.record.key.protocol_hash == "new-protocol"
    assert new.record.provenance["rescored_from_protocol"] == res.record.key.protocol_hash
    assert new.record.latency == res.record.latency and new.record.predictions == res.record.predictions


def test_rescore_refuses_changed_inputs(tmp_path, monkeypatch):
    from bench.core.errors import ConfigError
    from bench.tasks.fusion import FusionTask

    store = Store(tmp_path / "s")
    res = run_cell("hold-last", "aistpp", store=store)
    monkeypatch.setattr(FusionTask, "inputs_hash", lambda self: "other-inputs")
    with pytest.raises(ConfigError, match="inputs changed"):
        rescore(res.path, store)


def test_rescore_cli_reports_every_record_and_goes_on_past_a_refusal(tmp_path, capsys):
    from dataclasses import replace as _replace

    from bench.cli import main

    store = Store(tmp_path / "s")
    for m in ("hold-last", "ekf"):
        run_cell(m, "aistpp", store=store)
    assert main(["rescore", "--store", str(store.root)]) == 0
    assert "0 rescored, 0 refused of 2 records" in capsys.readouterr().out.replace("2 unchanged, ", "")
    stem = "fusion__aistpp__all__ekf__seed0"
    rec = store.get(stem)
    store.write_record(stem, _replace(rec, key=_replace(rec.key, dataset_revision="000000000000")))
    assert main(["rescore", "--store", str(store.root)]) == 1
    out = capsys.readouterr().out
    assert "refused" in out and "was made on 000000000000" in out and "1 unchanged, 0 rescored, 1 refused" in out
    assert main(["rescore", "nope.json", "--store", str(store.root)]) == 2
    assert "no record nope" in capsys.readouterr().err


def test_grid_leaves_out_pairs_with_no_task_in_common_and_lists_them(tmp_path):
    out = subprocess.run([sys.executable, "-m", "bench.cli", "grid", "--methods", "hold-last,ekf",
                          "--datasets", "aistpp,coco", "--store", str(tmp_path / "s")],
                         capture_output=True, text=True, timeout=600, env={**os.environ, "COLUMNS": "200"})
    assert out.returncode == 0, out.stderr
    for method in ("hold-last", "ekf"):
        assert f"left out {method} x coco: {method} is a fusion method; coco has keypoints2d" in out.stdout
    assert "2 method x dataset pair(s) left out" in out.stdout and "2 ran, 0 skipped (already stored), 0 failed" in out.stdout
    records = sorted(p.name for p in (tmp_path / "s" / "records").glob("*.json"))
    assert records == ["fusion__aistpp__all__ekf__seed0.json", "fusion__aistpp__all__hold-last__seed0.json"]


def test_every_suite_cell_fits_and_every_dataset_declares_real_tasks():
    from bench.datasets.registry import datasets
    from bench.run.runner import fits
    from bench.run.suites import SUITES
    from bench.tasks import TASKS

    for name in datasets:
        served = datasets.get(name).tasks
        assert served is None or (served and set(served) <= set(TASKS)), name
    assert all(fits(c) is None for cells in SUITES.values() for c in cells)
