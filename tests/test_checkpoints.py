"""Per-fold fits in records, checkpoint packs between machines' caches, and the grid's summary."""

import hashlib
import io
import json
import shutil
import tarfile
from pathlib import Path

import pytest

from bench.cli import main
from bench.core.errors import ConfigError
from bench.run import checkpoints as ck
from bench.run.grid import Cell, grid_summary, run_grid
from bench.run.store import Store


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A two-subject gesture set (so LOSO has two folds) and an empty checkpoint cache for this module."""
    mp = pytest.MonkeyPatch()
    root = tmp_path_factory.mktemp("ck")
    mp.setenv("BENCH_CACHE", str(root / "cache_a"))
    assert main(["data", "synth", "gestures-sim", "--out", str(root / "data"), "--subjects", "2", "--reps", "1"]) == 0
    yield root
    mp.undo()


def _metrics(store: Store) -> dict:
    return {p.name: [(m.name, m.value) for m in r.metrics] for p, r in store.records()}


def _cells() -> list[Cell]:
    return [Cell("skeleton-cnn", "gestures-sim"), Cell("majority", "gestures-sim")]


def test_trained_then_loaded_then_installed_elsewhere(tiny, monkeypatch):
    data = str(tiny / "data")
    first, again, there = Store(tiny / "first"), Store(tiny / "again"), Store(tiny / "there")
    a = run_grid(_cells(), store=first, workers=1, data_root=data)
    assert [o.status for o in a] == ["ran", "ran"]
    cnn = first.get(Path(a[0].record).stem)
    fits = ck.record_fits(cnn)
    assert [f["how"] for f in fits] == ["trained", "trained"]            # one model per fold, fitted now
    for f in fits:                                                       # the file the fold wrote, by its hash
        (entry,) = f["files"]
        path = tiny / "cache_a" / "checkpoints" / entry["file"]
        assert hashlib.sha256(path.read_bytes()).hexdigest() == entry["sha256"] and path.stat().st_size == entry["bytes"]
    assert [f["how"] for f in ck.record_fits(first.get(Path(a[1].record).stem))] == ["fitted", "fitted"]
    summ = grid_summary(a, first, 12.5)
    assert summ["folds"] == {"fitted": 2, "trained": 2} and summ["inference_only"] is False

    b = run_grid(_cells(), store=again, workers=1, data_root=data)   # the same cache: every model loaded
    assert [f["how"] for f in ck.record_fits(again.get(Path(b[0].record).stem))] == ["loaded", "loaded"]
    assert _metrics(again) == _metrics(first)

    files = ck.needed(first.records())
    assert len(files) == 2 and all(v["records"] == [Path(a[0].record).stem] for v in files.values())
    assert [r["state"] for r in ck.inventory(files)] == ["present", "present"]
    pack = tiny / "pack.tar"
    assert main(["checkpoints", "pack", "--store", str(first.root), "--out", str(pack)]) == 0
    assert main(["checkpoints", "pack", "--store", str(first.root), "--out", str(tiny / "pack2.tar")]) == 0
    assert (tiny / "pack2.tar").read_bytes() == pack.read_bytes()       # canonical: the same files, the same bytes

    monkeypatch.setenv("BENCH_CACHE", str(tiny / "cache_b"))            # another machine: an empty cache
    assert [r["state"] for r in ck.inventory(files)] == ["missing", "missing"]
    assert main(["checkpoints", "install", str(pack)]) == 0
    assert ck.install_pack(pack) == {"installed": 0, "replaced": 0, "present": 2}
    c = run_grid(_cells(), store=there, workers=1, data_root=data)
    assert [f["how"] for f in ck.record_fits(there.get(Path(c[0].record).stem))] == ["loaded", "loaded"]
    assert _metrics(there) == _metrics(first)
    summ = grid_summary(c, there, 3.0)
    assert summ["inference_only"] is True and summ["folds"] == {"fitted": 2, "loaded": 2}
    assert summ["checkpoints"] == {"files": 2, "bytes": sum(int(v["bytes"]) for v in files.values()), "shipped": 0}
    assert [row["fits"] for row in summ["cells"]] == ["loaded 2", "fitted 2"]


def test_shipped_with_the_checkout_then_loaded_by_a_clone_with_an_empty_cache(tiny, monkeypatch, capsys):
    """`bench checkpoints ship` writes the records' checkpoints and a manifest into a folder; a run whose cache
    lacks a model reads it from there (logged as loaded, source shipped), with the same metrics. A shipped file
    that differs from its manifest is not used: one warning, and the fold is trained."""
    data, shipped = str(tiny / "data"), tiny / "shipped"
    first = Store(tiny / "ship_first")
    a = run_grid(_cells(), store=first, workers=1, data_root=data)      # cache_a has the models (test above)
    assert main(["checkpoints", "ship", "--store", str(first.root), "--out", str(shipped)]) == 0
    assert "2 checkpoint(s)" in capsys.readouterr().out
    listed = json.loads((shipped / "MANIFEST.json").read_text())
    assert sorted(e["file"] for e in listed["files"]) == sorted(p.name for p in shipped.glob("*.pt"))
    assert main(["checkpoints", "ship", "--store", str(first.root), "--out", str(shipped)]) == 0
    assert "0 written, 0 removed" in capsys.readouterr().out             # unchanged files are left as they are
    one = dict(list(ck.needed(first.records()).items())[:1])
    for prune, kept in ((False, 2), (True, 1)):     # some records: the folder's others kept; a whole store: exact
        copy = tiny / f"shipped_{prune}"
        shutil.copytree(shipped, copy)
        out = ck.ship(one, copy, prune=prune)
        assert len(out["files"]) == kept == len(list(copy.glob("*.pt"))) and out["removed"] == 2 - kept

    monkeypatch.setenv("BENCH_CACHE", str(tiny / "cache_c"))            # a clone: empty cache, shipped folder
    monkeypatch.setenv("BENCH_SHIPPED", str(shipped))
    files = ck.needed(first.records())
    assert [r["state"] for r in ck.inventory(files)] == ["shipped", "shipped"]
    clone = Store(tiny / "clone")
    c = run_grid(_cells(), store=clone, workers=1, data_root=data)
    fits = ck.record_fits(clone.get(Path(c[0].record).stem))
    assert [f["how"] for f in fits] == ["loaded", "loaded"]
    assert {e["source"] for f in fits for e in f["files"]} == {"shipped"}
    assert _metrics(clone) == _metrics(first)
    summ = grid_summary(c, clone, 3.0)
    assert summ["inference_only"] is True and summ["checkpoints"]["shipped"] == 2
    assert not list((tiny / "cache_c" / "checkpoints").glob("*.pt"))   # read from the folder, never copied

    victim = sorted(shipped.glob("*.pt"))[0]
    victim.write_bytes(victim.read_bytes()[:-1] + b"x")                 # damaged: its sha256 no longer matches
    capsys.readouterr()
    d = run_grid(_cells()[:1], store=Store(tiny / "damaged"), workers=1, data_root=data)
    hows = sorted(f["how"] for f in ck.record_fits(Store(tiny / "damaged").get(Path(d[0].record).stem)))
    assert hows == ["loaded", "trained"]
    assert f"warning: shipped checkpoint {victim.name} could not be used" in capsys.readouterr().err
    monkeypatch.setenv("BENCH_SHIPPED", "off")                          # off: only the cache counts
    assert ck.shipped_dir() is None
    assert [r["state"] for r in ck.inventory(files)] == ["present", "missing"]   # the retrained one, the other


def test_grid_summary_file_from_the_command(tiny, capsys):
    out = tiny / "summary.json"
    assert main(["grid", "--methods", "majority", "--datasets", "gestures-sim", "--data-root", str(tiny / "data"),
                 "--store", str(tiny / "cli"), "--workers", "1", "--summary", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["status"] == {"ran": 1} and doc["cells"][0]["fits"] == "fitted 2" and doc["wall_s"] > 0
    assert doc["machine"]["cpu_count"] >= 1 and "git_sha" in doc["machine"]
    assert "folds of the cells that ran: 2 fitted" in capsys.readouterr().out


def test_fits_are_found_through_rescored_and_streamed_records():
    fits = [{"how": "loaded", "files": []}]

    class R:
        provenance = {"rescored_from_protocol": "x", "inference_provenance": {"offline_provenance": {"fits": fits}}}

    assert ck.record_fits(R()) == fits
    R.provenance = {"wall_time_s": 1.0}
    assert ck.record_fits(R()) is None and ck.summary(None) == "not recorded"


def _tar(members, path: Path) -> Path:
    with tarfile.open(path, "w") as tar:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return path


def _manifest(*files) -> bytes:
    return json.dumps({"format": ck.FORMAT, "version": 1, "files": [
        {"file": n, "sha256": hashlib.sha256(d).hexdigest(), "bytes": len(d)} for n, d in files]}).encode()


@pytest.mark.parametrize("case, expected", [
    ("cut", "cut short"), ("tampered", "sha256 differs"), ("escape", "must be a plain file name"),
    ("unlisted", "is not a file its MANIFEST.json lists"), ("link", "expected a regular file"),
    ("gzip", "expected an uncompressed tar"), ("order", "the first member must be MANIFEST.json"),
    ("missing", "are not in it"), ("notjson", "is not JSON"), ("format", "expected \"format\""),
])
def test_hostile_packs_are_one_error_line_and_write_nothing_unchecked(tmp_path, monkeypatch, capsys, case, expected):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path / "cache"))
    good = ("m-a-b-s0.pt", b"weights" * 100)
    path = tmp_path / "p.tar"
    if case == "cut":
        _tar([("MANIFEST.json", _manifest(good)), ("checkpoints/" + good[0], good[1])], path)
        path.write_bytes(path.read_bytes()[:1200])
    elif case == "tampered":
        _tar([("MANIFEST.json", _manifest(good)), ("checkpoints/" + good[0], b"W" + good[1][1:])], path)
    elif case == "escape":
        _tar([("MANIFEST.json", _manifest(("../evil.pt", b"x"))), ("checkpoints/../evil.pt", b"x")], path)
    elif case == "unlisted":
        _tar([("MANIFEST.json", _manifest(good)), ("checkpoints/other.pt", good[1])], path)
    elif case == "link":
        with tarfile.open(path, "w") as tar:
            tar.addfile(_info("MANIFEST.json", _manifest(good)), io.BytesIO(_manifest(good)))
            link = tarfile.TarInfo("checkpoints/" + good[0])
            link.type, link.linkname = tarfile.SYMTYPE, "/etc/passwd"
            tar.addfile(link)
    elif case == "gzip":
        with tarfile.open(path, "w:gz") as tar:
            tar.addfile(_info("MANIFEST.json", _manifest(good)), io.BytesIO(_manifest(good)))
    elif case == "order":
        _tar([("checkpoints/" + good[0], good[1]), ("MANIFEST.json", _manifest(good))], path)
    elif case == "missing":
        _tar([("MANIFEST.json", _manifest(good, ("m-c-d-s0.pt", b"y")))] + [("checkpoints/" + good[0], good[1])], path)
    elif case == "notjson":
        _tar([("MANIFEST.json", b"{not json")], path)
    else:
        _tar([("MANIFEST.json", json.dumps({"format": "zip", "files": []}).encode())], path)
    assert main(["checkpoints", "install", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and str(path) in err[0] and expected in err[0], err
    written = sorted(p.name for p in (tmp_path / "cache" / "checkpoints").glob("*")) if (tmp_path / "cache").exists() else []
    assert written == ([good[0]] if case == "missing" else []), written   # only whole, checked files land
    assert not (tmp_path / "evil.pt").exists()


def _info(name: str, data: bytes) -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.size = len(data)
    return info


def test_pack_refuses_a_checkpoint_this_cache_lacks(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path))
    files = {"m-a-b-s0.pt": {"sha256": "0" * 64, "bytes": 3, "records": ["r"]}}
    with pytest.raises(ConfigError, match="m-a-b-s0.pt is missing"):
        ck.write_pack(files, tmp_path / "x.tar")
    assert not (tmp_path / "x.tar").exists()


def test_what_learns():
    """A fold of a method that keeps the base class's fit says "none", not "fitted"; the tracker learns when its
    pose source does."""
    from bench.methods.registry import methods

    learns = {m: methods.get(m)(seed=0).learns() if m != "pose-tracker" else None
              for m in ("blazepose", "hold-last", "ekf", "knn-dtw", "majority", "mean-pose", "skeleton-cnn")}
    assert learns == {"blazepose": False, "hold-last": False, "ekf": False, "knn-dtw": True, "majority": True,
                      "mean-pose": True, "skeleton-cnn": True}
    tracker = methods.get("pose-tracker")
    assert [tracker(tracker.Config(pose_source=s), seed=0).learns() for s in ("oracle-noisy", "blazepose",
                                                                                  "mc-hrnet-am")] == [False, False, True]
