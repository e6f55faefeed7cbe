"""The checkpoints shipped with the checkout (models/checkpoints): exactly the models the committed records' folds
used, each with the sha256 its records and the manifest name, and a committed cell run by a clone with an empty
cache loads its models from there and reproduces its record."""

import json

from bench.core.paths import LEADERBOARDS
from bench.core.shipped import MANIFEST, SHIPPED_DIR, manifest_files
from bench.report.compare import check_paths
from bench.run import checkpoints as ck
from bench.run.runner import run_cell
from bench.run.store import Store


def test_the_shipped_folder_holds_every_committed_records_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path / "empty"))         # nothing cached: only shipped files count
    monkeypatch.delenv("BENCH_SHIPPED", raising=False)
    files = ck.needed(Store(LEADERBOARDS / "results").records())
    assert len(files) > 50
    rows = ck.inventory(files)
    assert [r["file"] for r in rows if r["state"] != "shipped"] == []
    listed = manifest_files(SHIPPED_DIR)
    assert set(listed) == set(files)                                    # no file shipped that no record uses
    assert all(listed[n]["sha256"] == files[n]["sha256"] for n in files)
    on_disk = {p.name for p in SHIPPED_DIR.iterdir()} - {MANIFEST, "SOURCE.md"}
    assert on_disk == set(files)
    doc = json.loads((SHIPPED_DIR / MANIFEST).read_text())
    assert len(doc["git_sha"]) == 40 and doc["store"] == "leaderboards/results"   # where ship read the records


def test_a_committed_cell_loads_its_shipped_models_into_an_empty_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("BENCH_SHIPPED", raising=False)
    store = Store(tmp_path / "store")
    run_cell("skeleton-cnn", "service-sim", split="random-75-25", store=store)
    ((_, rec),) = store.records()
    fits = ck.record_fits(rec)
    assert [f["how"] for f in fits] == ["loaded"]
    assert [e["source"] for f in fits for e in f["files"]] == ["shipped"]
    checks = check_paths(LEADERBOARDS / "results", store.root)
    assert len(checks) == 1 and checks[0].ok, checks
