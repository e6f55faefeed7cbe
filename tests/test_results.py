import json
import os

import numpy as np
import pytest

from bench.core.errors import StoreError
from bench.core.files import atomic_write_bytes
from bench.run.store import Store, record_from_json
from bench.run.runner import run_cell


def test_record_carries_provenance_and_round_trips(store):
    res = run_cell("hold-last", "aistpp", store=store)
    assert not res.skipped
    raw = json.loads(res.path.read_text())
    for field in ("git_sha", "git_dirty", "packages", "python", "cpu", "threads", "date", "wall_time_s"):
        assert field in raw["provenance"]
    for field in ("task", "dataset", "dataset_revision", "split", "method", "method_version", "config_hash",
                  "seed", "protocol_hash"):
        assert field in raw["key"]
    assert raw["predictions"]["sha256"] and raw["schema_version"] == 1
    again = record_from_json(res.path.read_text(), res.path)
    assert again.metric("mpjpe@100ms").value == res.record.metric("mpjpe@100ms").value
    preds = store.load_predictions(again)
    assert [p.episode_id for p in preds] == ["gBR_sBM_cAll_d04_mBR0_ch03@100ms", "gBR_sBM_cAll_d04_mBR0_ch03@400ms"]
    assert preds[0].joints3d.shape == (360, 17, 3)


def test_same_cell_is_skipped_unless_forced(store):
    first = run_cell("hold-last", "aistpp", store=store)
    second = run_cell("hold-last", "aistpp", store=store)
    assert second.skipped and second.record.provenance["date"] == first.record.provenance["date"]
    third = run_cell("hold-last", "aistpp", store=store, force=True)
    assert not third.skipped


def test_changed_key_runs_again(store):
    run_cell("hold-last", "aistpp", store=store)
    assert not run_cell("hold-last", "aistpp", store=store, limit=1).skipped


def test_failed_write_keeps_the_old_record(store, monkeypatch):
    res = run_cell("hold-last", "aistpp", store=store)
    before = res.path.read_bytes()

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(StoreError, match="disk full"):      # one clear error, the old record intact
        run_cell("hold-last", "aistpp", store=store, force=True)
    monkeypatch.undo()
    assert res.path.read_bytes() == before
    leftovers = [p for p in store.root.rglob("*") if p.name.endswith(".tmp")]
    assert leftovers == []


def test_corrupt_record_is_a_store_error(tmp_path):
    p = tmp_path / "records" / "x.json"
    p.parent.mkdir(parents=True)
    p.write_text('{"schema_version": 1,\n "key": ')
    with pytest.raises(StoreError, match=r"x.json:2: invalid JSON"):
        Store(tmp_path).records()
    p.write_text('{"schema_version": 99}')
    with pytest.raises(StoreError, match="expected schema_version 1"):
        Store(tmp_path).records()


def test_tampered_predictions_are_detected(store):
    res = run_cell("hold-last", "aistpp", store=store)
    path = store.root / res.record.predictions["path"]
    atomic_write_bytes(path, path.read_bytes() + b"x")
    with pytest.raises(StoreError, match="do not match the hash"):
        store.load_predictions(res.record)


def test_frame_has_a_row_per_cell_and_metric(store):
    run_cell("hold-last", "aistpp", store=store)
    run_cell("ekf", "aistpp", store=store)
    df = store.frame()
    assert len(df) == 12 and set(df["method"]) == {"hold-last", "ekf"}
    assert np.isfinite(df["value"]).all() and (df["synthetic"] == False).all()  # noqa: E712


def test_the_typed_cell_key_is_stored_as_is_and_read_back_unchanged():
    """Every committed record reads into a CellKey and writes back to the same bytes (no field dropped, added or
    reformatted); a mistyped, missing or unknown key field is one StoreError naming it."""
    from bench.core.paths import LEADERBOARDS
    from bench.core.types import CellKey, PretrainKey
    from bench.run.store import read_record, record_to_json

    paths = sorted((LEADERBOARDS / "results" / "records").glob("*.json"))
    assert paths
    for path in paths:
        rec = read_record(path)
        assert isinstance(rec.key, CellKey) and record_to_json(rec) == path.read_text(), path.name
        assert CellKey.from_dict(rec.key.as_dict()) == rec.key
    pre = next(read_record(p) for p in paths if "__pre-" in p.name).key.pretrain
    assert isinstance(pre, PretrainKey) and pre.spec.startswith(pre.dataset)
    raw = json.loads(paths[0].read_text())
    for field, value, message in (("seed", "0", "key.seed: expected an integer"),
                                  ("method", None, "key.method: expected a string"),
                                  ("colour", "red", "key: unexpected field 'colour'"),
                                  ("pretrain", {"dataset": "x"}, "key.pretrain: expected an object")):
        bad = {**raw, "key": {**raw["key"], field: value}}
        if value is None:
            del bad["key"][field]
        with pytest.raises(StoreError, match=message):
            record_from_json(json.dumps(bad), paths[0])
