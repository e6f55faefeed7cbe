"""Exports a newcomer opens elsewhere: MCAP for Foxglove (its own schemas beside the raw skeletons), still images,
atomic writes, the record's own store, and the standard COCO results JSON that `bench score` reads."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap_ros2")
from mcap.reader import make_reader  # noqa: E402

from bench.core.paths import LEADERBOARDS, REPO_ROOT  # noqa: E402
from bench.geometry.skeletons import COCO17  # noqa: E402

COCO_RECORD = LEADERBOARDS / "results" / "records" / "keypoints2d__coco__val__blazepose__seed0.json"
COCO_GT = REPO_ROOT / "datasets" / "samples" / "coco" / "test_coco.json"


def _bench(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-m", "bench.cli", *args], capture_output=True, text=True, timeout=600,
                          env=env, cwd=cwd)


def _json_messages(path: Path) -> dict[str, list[tuple[str, int, dict]]]:
    """topic -> [(schema name, log time, decoded JSON)] of the JSON-encoded channels."""
    out: dict[str, list] = {}
    with open(path, "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            if channel.message_encoding == "json":
                out.setdefault(channel.topic, []).append((schema.name, message.log_time, json.loads(message.data)))
    return out


def test_a_still_image_run_exports_one_message_per_image_with_foxglove_annotations(tmp_path):
    out = _bench("export", "mcap", "--run", str(COCO_RECORD), "--out", str(tmp_path / "coco.mcap"))
    assert out.returncode == 0, out.stderr
    msgs = _json_messages(tmp_path / "coco.mcap")
    truth = {t: m for t, m in msgs.items() if t.endswith("/ground_truth/annotations")}
    preds = {t: m for t, m in msgs.items() if t.endswith("/prediction/annotations")}
    # the run's 12 episodes: the sample's four images, each also motion-blurred and occluded (the task's copies)
    assert len(truth) == 12 and len(preds) == 12 and sum("blur" in t for t in truth) == 4
    times = sorted(m[0][1] for m in truth.values())
    assert times == [k * 1_000_000_000 for k in range(12)]          # one image a second, in their order
    for (name, _, msg), in truth.values():
        assert name == "foxglove.ImageAnnotations"
        kinds = {a["type"] for a in msg["points"]}
        assert kinds == {1, 4}                                       # joint POINTS and bone LINE_LIST per person
        pts = [p for a in msg["points"] if a["type"] == 1 for p in a["points"]]
        assert pts and all(set(p) == {"x", "y"} and np.isfinite([p["x"], p["y"]]).all() for p in pts)
    with open(tmp_path / "coco.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert schemas["foxglove.ImageAnnotations"].encoding == "jsonschema"
    assert "points" in json.loads(schemas["foxglove.ImageAnnotations"].data)["properties"]


def test_a_3d_run_exports_scene_updates_for_the_3d_panel(tmp_path):
    from bench.report.export import export_run_mcap
    from bench.run.runner import prepared_episodes
    from bench.run.store import Store, read_record

    store = Store(LEADERBOARDS / "results")
    path = store.records_dir / "fusion__aistpp__all__ekf__seed0.json"
    record = read_record(path)
    written = export_run_mcap(store, record, tmp_path / "ekf.mcap", episodes=prepared_episodes(record))
    msgs = _json_messages(written)
    scene = next(m for t, m in msgs.items() if t.endswith("/prediction/scene"))
    name, _, update = scene[-1]                  # a late frame: the delayed full-body stream has arrived
    assert name == "foxglove.SceneUpdate"
    (entity,) = update["entities"]
    assert entity["frame_id"] == "world" and len(entity["spheres"]) == 17          # COCO-17 joints
    (bones,) = entity["lines"]
    assert bones["type"] == 2 and len(bones["points"]) == 2 * len(COCO17.edges)   # every bone, as point pairs
    gt = next(m for t, m in msgs.items() if t.endswith("/ground_truth/scene"))
    assert gt[-1][2]["entities"][0]["spheres"][0]["color"] != entity["spheres"][0]["color"]
    early = scene[0][2]["entities"][0]                                           # joints not yet seen: left out
    assert len(early["spheres"]) < 17 and all(np.isfinite(s["pose"]["position"]["x"]) for s in early["spheres"])


def test_a_failed_export_leaves_no_partial_file(tmp_path, monkeypatch):
    from bench.io import mcap_io

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(mcap_io, "_image_annotations", broken)
    from bench.report.export import export_run_mcap
    from bench.run.runner import prepared_episodes
    from bench.run.store import Store, read_record

    store = Store(LEADERBOARDS / "results")
    with pytest.raises(RuntimeError):
        record = read_record(COCO_RECORD)
        export_run_mcap(store, record, tmp_path / "x.mcap", episodes=prepared_episodes(record))
    assert list(tmp_path.iterdir()) == []


def test_a_record_file_is_read_against_its_own_store(tmp_path):
    store = tmp_path / "mine"
    assert _bench("run", "hold-last", "aistpp", "--limit", "1", "--store", str(store)).returncode == 0
    record = store / "records" / "fusion__aistpp__all__hold-last__seed0__limit1.json"
    out = _bench("export", "mcap", "--run", str(record), cwd=tmp_path)         # no --store: the record's own
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "fusion__aistpp__all__hold-last__seed0__limit1.mcap").is_file()   # default --out: cwd
    wrong = _bench("export", "mcap", "--run", str(record), "--store", str(LEADERBOARDS / "results"))
    assert wrong.returncode == 2 and "is a record of the store" in wrong.stderr
    rescored = _bench("rescore", str(record))                                   # rescore finds its store alike
    assert rescored.returncode == 0 and "1 unchanged, 0 rescored, 0 refused of 1 records" in rescored.stdout


def test_coco_results_export_scores_like_the_record(tmp_path):
    out = _bench("export", "coco-results", "--run", str(COCO_RECORD), "--out", str(tmp_path / "res.json"))
    assert out.returncode == 0, out.stderr
    results = json.loads((tmp_path / "res.json").read_text())
    assert results and all(set(r) == {"image_id", "category_id", "keypoints", "score"} for r in results)
    assert all(len(r["keypoints"]) == 51 for r in results)
    scored = _bench("score", "coco-keypoints", str(COCO_GT), str(tmp_path / "res.json"), "--json")
    assert scored.returncode == 0, scored.stderr
    ap = json.loads(scored.stdout)["AP"]
    stored = next(m for m in json.loads(COCO_RECORD.read_text())["metrics"] if m["name"] == "oks_ap")
    assert ap == pytest.approx(stored["value"], abs=1e-12)
    fusion = LEADERBOARDS / "results" / "records" / "fusion__aistpp__all__ekf__seed0.json"
    refused = _bench("export", "coco-results", "--run", str(fusion))
    assert refused.returncode == 2 and "keypoint detections; this run is the fusion task" in refused.stderr
