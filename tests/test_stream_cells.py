"""Streaming cells (``bench run --stream MODEL``): the offline cell's outputs streamed at a per-step time, scored
by the task, stored under a key that names the latency model."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from bench.core.errors import ConfigError
from bench.report.deadline import streaming_values
from bench.report.leaderboard import tables
from bench.run.runner import Cell, planned, prepared_episodes, rescore, run_cell
from bench.run.store import Store
from bench.tasks import task_impl

ROOT = Path(__file__).resolve().parents[1]


def _metrics(record) -> dict[str, tuple]:
    return {m.name: (m.value, m.ci_low, m.ci_high) for m in record.metrics}


def test_at_latency_zero_the_streaming_cell_scores_as_the_offline_cell(tmp_path: Path) -> None:
    store = Store(tmp_path / "store")
    res = run_cell("hold-last", "aistpp", store=store, stream="fixed:0")
    offline = store.get("fusion__aistpp__all__hold-last__seed0")
    assert offline is not None, "the offline cell is run first and stored"
    assert res.path.stem == "fusion__aistpp__all__hold-last__seed0__stream-fixed-0"
    assert res.record.key.stream == "fixed:0" and res.record.key.method == "hold-last"
    assert _metrics(res.record) == _metrics(offline)          # every output ready on arrival: the offline score


def test_a_late_streaming_cell_is_the_deadline_curve_at_its_latency_with_cis(tmp_path: Path) -> None:
    store = Store(tmp_path / "store")
    res = run_cell("ekf", "aistpp", store=store, stream="fixed:100")
    offline = store.get("fusion__aistpp__all__ekf__seed0")
    values, stale = streaming_values(offline, store, (100.0,))
    primary = task_impl("fusion").spec.primary
    got = {m.name: m for m in res.record.metrics}
    assert got[primary].value == values[0][primary]
    assert got[primary].value > {m.name: m.value for m in offline.metrics}[primary]   # late outputs are worse
    assert got[primary].ci_low <= got[primary].value <= got[primary].ci_high
    info = res.record.extras["streaming"]
    assert info["model"] == "fixed:100" and info["latency_ms"] == 100.0 and info["staleness_ms"] == stale[0]
    assert info["offline_record"] == "fusion__aistpp__all__ekf__seed0"
    again = run_cell("ekf", "aistpp", store=store, stream="fixed:100")
    assert again.skipped and _metrics(again.record) == _metrics(res.record)


def test_measured_takes_the_offline_cells_own_step_time(tmp_path: Path) -> None:
    store = Store(tmp_path / "store")
    res = run_cell("hold-last", "aistpp", store=store, stream="measured")
    offline = store.get("fusion__aistpp__all__hold-last__seed0")
    assert res.record.key.stream == "measured"
    assert res.record.extras["streaming"]["latency_ms"] == offline.latency.p50_ms
    scaled = run_cell("hold-last", "aistpp", store=store, stream="scaled:3")
    assert scaled.record.extras["streaming"]["latency_ms"] == pytest.approx(3 * offline.latency.p50_ms)
    stem, key, _, _ = planned(Cell("hold-last", "aistpp", "fusion", stream="scaled:3"))
    assert stem == scaled.path.stem and key == scaled.record.key


def test_streaming_cells_have_tables_of_their_own_and_rescore_in_place(tmp_path: Path) -> None:
    store = Store(tmp_path / "store")
    run_cell("hold-last", "aistpp", store=store, stream="fixed:100")
    offline_bytes = store.record_path("fusion__aistpp__all__hold-last__seed0").read_bytes()
    slugs = {t.slug: t for t in tables(store, tmp_path / "lb")}
    assert "fusion__aistpp__all" in slugs and "fusion__aistpp__all__stream-fixed-100" in slugs
    assert "streamed (fixed:100 per-step time)" in slugs["fusion__aistpp__all__stream-fixed-100"].title
    path = store.record_path("fusion__aistpp__all__hold-last__seed0__stream-fixed-100")
    again = rescore(path, store)
    assert again.skipped and again.path == path               # nothing changed, and under its own name
    assert store.record_path("fusion__aistpp__all__hold-last__seed0").read_bytes() == offline_bytes


def test_tasks_that_are_not_streamed_and_bad_models_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not streamed"):
        run_cell("majority", "cad60-sim", task="action", split="loso", store=tmp_path / "s", stream="measured")
    with pytest.raises(ConfigError, match="latency model 'slow'"):
        run_cell("hold-last", "aistpp", store=tmp_path / "s", stream="slow")


def test_bench_run_stream_from_the_command_line(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "bench.cli", "run", "hold-last", "aistpp", "--stream", "fixed:50",
           "--store", str(tmp_path / "store")]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "streamed at 50 ms per step (fixed:50" in " ".join(out.stdout.split())
    bad = subprocess.run([*cmd[:-2], "--stream", "fixed:-1", "--store", str(tmp_path / "s2")], cwd=ROOT,
                         capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("error: ") and len(bad.stderr.strip().splitlines()) == 1
    rec = json.loads((tmp_path / "store" / "records" /
                      "fusion__aistpp__all__hold-last__seed0__stream-fixed-50.json").read_text())
    assert rec["key"]["stream"] == "fixed:50"


def test_a_posetrack18_video_labelled_every_4th_frame_streams_from_its_labelled_frames(tmp_path: Path) -> None:
    """PoseTrack18's own files (the adapter and writer of bench.datasets.posetrack18): a 24-frame video of two
    people walking 6 px a frame, annotated on every 4th frame only (``is_labeled``), as the val set is outside its
    dense middle. At 100 ms (3 frames) a top-down method is busy with frame 4m until 4m + 3, then waits for the
    next labelled frame: each labelled frame is scored with the output of the labelled frame 4 before it (none for
    frame 0), which is the offline cell's stored predictions re-indexed here."""
    import numpy as np

    from bench.core.types import Episode, Prediction
    from bench.datasets import posetrack18
    from bench.datasets.registry import datasets
    from bench.geometry.skeletons import LAYOUTS

    t_n = 24
    # the two people: the shipped COCO sample's most complete person, scaled to 120 px and placed side by side
    coco = [(ep.joints2d[0, p], ep) for ep in datasets.get("coco")().episodes() for p in range(ep.joints2d.shape[1])]
    person = max(coco, key=lambda c: (np.nan_to_num(c[0][:, 2]) > 0).sum())[0][:, :2]
    person = (person - np.nanmin(person, 0)) * 120 / np.ptp(person[:, 1])
    base = np.stack([person + [30 + 160 * p, 40] for p in range(2)])
    xy = base[None] + np.array([6.0, 0.5]) * np.arange(t_n)[:, None, None, None]
    lab = np.arange(t_n) % 4 == 0
    joints = np.concatenate([xy, np.full(xy.shape[:3] + (1,), 1.0)], axis=-1)
    lo, hi = xy.min(2), xy.max(2)
    tracks = np.where(lab[:, None], np.arange(2)[None], -1)          # annotations on the labelled frames only
    src = Episode("000042_mpii_test", "posetrack18", "", 30.0, LAYOUTS["posetrack17"], joints2d=joints,
                  boxes=np.concatenate([lo, hi - lo], axis=-1), track_ids=tracks, labelled=lab,
                  frames=np.full((t_n, 240, 400, 3), 90, np.uint8), meta={"vid_id": "000042"})
    root = tmp_path / "pt18"
    posetrack18.write([src], root)
    store = Store(tmp_path / "store")
    res = run_cell("mean-pose", "posetrack18", store=store, data_root=str(root), pretrain="coco", stream="fixed:100")
    offline = store.get(res.record.extras["streaming"]["offline_record"])
    task = task_impl("keypoints2d")
    (ep,) = [e for e in prepared_episodes(offline, data_root=str(root)) if task.streamed(e)]
    np.testing.assert_array_equal(ep.labelled, lab)
    (pred,) = [p for p in store.load_predictions(offline) if p.episode_id == ep.id]
    source = np.where(np.arange(t_n) >= 4, 4 * (np.arange(t_n) // 4) - 4, -1)
    shifted_j = np.full_like(pred.joints2d, np.nan)
    shifted_s = None if pred.scores is None else np.full_like(pred.scores, np.nan)
    ok = source >= 0
    shifted_j[ok] = pred.joints2d[source[ok]]
    if shifted_s is not None:
        shifted_s[ok] = pred.scores[source[ok]]
    by_hand = task.values([ep], [Prediction(ep.id, joints2d=shifted_j, scores=shifted_s)])
    got = {m.name: m.value for m in res.record.metrics}
    assert {k: got[k] for k in by_hand} == pytest.approx(by_hand, abs=1e-12)
    assert got["kp_f"] < {m.name: m.value for m in offline.metrics}["kp_f"]   # 4 frames old: 24 px off
    at0 = run_cell("mean-pose", "posetrack18", store=store, data_root=str(root), pretrain="coco", stream="fixed:0")
    off = _metrics(offline)
    assert _metrics(at0.record) == {k: off[k] for k in _metrics(at0.record)}   # the clean video's metrics
