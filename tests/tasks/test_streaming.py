"""Streaming evaluation (bench.tasks.streaming, bench deadline): schedules and scores whose answers are derived here."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest

from bench.core.errors import ConfigError
from bench.core.types import Episode, Prediction
from bench.geometry.skeletons import COCO17
from bench.tasks.keypoints2d import Keypoints2DProtocol, Keypoints2DTask
from bench.tasks.streaming import (LatencyModel, expand_rows, frame_subset, hold_rows, schedule, staleness_ms,
                                   started)

TASK = Keypoints2DTask(Keypoints2DProtocol(perturbations=()))


def test_schedule_latency_zero_uses_every_frame_at_once():
    assert schedule(7, 30, 0).tolist() == list(range(7))


def test_schedule_one_and_a_half_frames_skips_frames_while_busy():
    # frame i arrives at i s. Frame 0 runs 0-1.5; then the newest frame is 1 (1.5-3.0); at 3.0 frame 3 has just
    # arrived (3.0-4.5), then 4 (4.5-6.0), 6 (6.0-7.5), 7 (7.5-9.0). An output counts from its finish time on,
    # ties included (frame 1's output is there at 3.0).
    assert schedule(10, 1, 1500).tolist() == [-1, -1, 0, 1, 1, 3, 4, 4, 6, 7]


def test_schedule_exactly_k_frames_has_no_rounding_at_the_ties():
    # 100 ms at 30 fps is exactly 3 frames: frames 0, 3, 6, ... are processed, each usable 3 frames later
    used = schedule(13, 30, 100)
    assert used.tolist() == [-1, -1, -1, 0, 0, 0, 3, 3, 3, 6, 6, 6, 9]
    assert schedule(13, 30, Fraction(100)).tolist() == used.tolist()
    # just under one frame: every frame is processed, each used one frame late
    assert schedule(6, 30, 33.3).tolist() == [-1, 0, 1, 2, 3, 4]
    assert staleness_ms(schedule(6, 30, 33.3), 30) == pytest.approx(1000 / 30)


def test_schedule_and_latency_model_errors():
    with pytest.raises(ConfigError, match="still images"):
        schedule(3, 0, 10)
    with pytest.raises(ConfigError, match=">= 0"):
        schedule(3, 30, -1)
    assert LatencyModel.parse("fixed:40").resolve(None) == 40
    assert LatencyModel.parse("scaled:2.5").resolve(10.0) == 25.0
    assert LatencyModel.parse("measured").resolve(7.0) == 7.0
    for bad in ("fast", "fixed:", "scaled:-1", "fixed:abc"):
        with pytest.raises(ConfigError, match="latency model"):
            LatencyModel.parse(bad)
    with pytest.raises(ConfigError, match="measured per-step time"):
        LatencyModel.parse("scaled:2").resolve(None)


def _video(t_n: int = 24, swap: bool = False) -> tuple[Episode, Prediction]:
    """Two people walking 6 px per frame (so a stale output is off), with predictions at seeded noise; with
    ``swap`` the two people change slots every frame (their track ids say who is who)."""
    rng = np.random.default_rng(3)
    base = np.stack([np.c_[rng.uniform(0, 60, 17), rng.uniform(0, 120, 17)] + [40 + 150 * p, 30]
                     for p in range(2)])                                                  # (2, 17, 2)
    step = np.array([6.0, 1.0])
    xy = base[None] + step * np.arange(t_n)[:, None, None, None]                          # (T, 2, 17, 2)
    tracks = np.tile(np.arange(2), (t_n, 1))
    if swap:
        odd = np.arange(t_n) % 2 == 1
        xy[odd] = xy[odd][:, ::-1]
        tracks[odd] = tracks[odd][:, ::-1]
    j = np.concatenate([xy, np.full(xy.shape[:3] + (1,), 2.0)], axis=-1)
    lo, hi = xy.min(2), xy.max(2)
    boxes = np.concatenate([lo, hi - lo], axis=-1)
    ep = Episode("walk", "toy-video", "", 30.0, COCO17, joints2d=j, boxes=boxes, track_ids=tracks)
    pred = j.copy()
    pred[..., :2] += rng.normal(0, 1.5, xy.shape)
    pred[..., 2] = rng.uniform(0.5, 1.0, xy.shape[:3])
    return ep, Prediction("walk", joints2d=pred, scores=pred[..., 2].mean(-1))


def _shifted(ep: Episode, pred: Prediction, source: np.ndarray) -> Prediction:
    """The offline predictions re-indexed by hand: frame i gets frame source[i]'s (slots follow no swap here)."""
    out = np.full_like(pred.joints2d, np.nan)
    sc = np.full_like(pred.scores, np.nan)
    ok = source >= 0
    out[ok], sc[ok] = pred.joints2d[source[ok]], pred.scores[source[ok]]
    return Prediction(pred.episode_id, joints2d=out, scores=sc)


def test_latency_zero_is_the_offline_score():
    ep, pred = _video()
    streamed = TASK.stream(ep, pred, schedule(ep.num_frames, ep.fps, 0))
    offline = {m.name: m.value for m in TASK.score([ep], [pred], 0)}
    assert TASK.values([ep], [streamed]) == pytest.approx({k: offline[k] for k in TASK.values([ep], [streamed])},
                                                          abs=1e-12)
    assert offline["oks_ap"] > 0.5


@pytest.mark.parametrize("k", [1, 2, 3])
def test_k_frames_late_is_the_offline_score_of_the_predictions_k_frames_old(k):
    """At exactly k frames of compute the method does frames 0, k, 2k, ...; frame i uses frame k*floor(i/k) - k:
    the predictions shifted by k frames, plus the skipped frames' staleness."""
    ep, pred = _video()
    t = np.arange(ep.num_frames)
    source = np.where(t >= k, k * (t // k) - k, -1)
    streamed = TASK.stream(ep, pred, schedule(ep.num_frames, 30, Fraction(1000 * k, 30)))
    ours, by_hand = TASK.values([ep], [streamed]), TASK.values([ep], [_shifted(ep, pred, source)])
    assert ours == pytest.approx(by_hand, abs=1e-12)
    assert ours["oks_ap"] < TASK.values([ep], [pred])["oks_ap"]          # late outputs are off the moving people


def test_stale_outputs_follow_the_track_ids_not_the_slots():
    ep, pred = _video(swap=True)
    used = schedule(ep.num_frames, 30, 20)                                # one frame late, every frame done
    streamed = TASK.stream(ep, pred, used)
    # frame 5 (odd: slots swapped) gets frame 4's output (unswapped): person in slot 0 at 5 is track 1 = slot 1 at 4
    assert ep.track_ids[5, 0] == 1 and ep.track_ids[4, 1] == 1
    np.testing.assert_array_equal(streamed.joints2d[5, 0], pred.joints2d[4, 1])
    assert np.isnan(streamed.joints2d[0]).all()


def test_schedule_on_a_sparsely_labelled_video_starts_on_labelled_frames_only():
    """Frames 0, 4, 8 labelled, 1.5 frames of compute: it starts on 0 at once, then (frame 1 arrived, unlabelled)
    waits for 4, then 8; frame i uses the newest of those finished by its arrival."""
    lab = np.zeros(9, bool)
    lab[::4] = True
    np.testing.assert_array_equal(started(9, 30, 50, lab), [0, 4, 8])
    np.testing.assert_array_equal(schedule(9, 30, 50, lab), [-1, -1, 0, 0, 0, 0, 4, 4, 4])
    np.testing.assert_array_equal(schedule(9, 30, 0, lab), [0, 0, 0, 0, 4, 4, 4, 4, 8])
    # at 5 frames (167 ms) it is still busy with 0 when 4 arrives and starts on 4 at 5, so frame 8 uses 0
    np.testing.assert_array_equal(schedule(9, 30, Fraction(500, 3), lab), [-1] * 5 + [0] * 4)
    assert len(started(9, 30, 50, np.zeros(9, bool))) == 0


def test_a_sparsely_labelled_video_streams_from_its_labelled_frames():
    """Every 4th frame labelled (PoseTrack18 val's pattern outside its dense middle): at latency 0 the offline
    score; at k frames, each labelled frame scored with the output of the newest labelled frame finished by then,
    re-indexed by hand."""
    ep, pred = _video()
    lab = np.zeros(ep.num_frames, bool)
    lab[::4] = True
    sparse = Episode(**{**{f: getattr(ep, f) for f in ep.__dataclass_fields__}, "labelled": lab})
    np.testing.assert_array_equal(TASK.startable(sparse), lab)
    assert TASK.startable(ep) is None
    at0 = TASK.stream(sparse, pred, schedule(ep.num_frames, 30, 0, lab))
    assert TASK.values([sparse], [at0]) == pytest.approx(TASK.values([sparse], [pred]), abs=1e-12)
    # (frame started on, finish in frames): with k <= 4 a start on 4m is free at 4m and finishes at 4m + k; with
    # k = 5 the start on 0 ends at 5 (4 has arrived: start it), 4 at 10 (8), 8 at 15 (12), 12 at 20 (20)
    runs = {1: [(f, f + 1) for f in range(0, 24, 4)], 2: [(f, f + 2) for f in range(0, 24, 4)],
            5: [(0, 5), (4, 10), (8, 15), (12, 20), (20, 25)]}
    for k, done in runs.items():
        source = np.array([max((f for f, fin in done if fin <= i), default=-1) for i in range(ep.num_frames)])
        streamed = TASK.stream(sparse, pred, schedule(ep.num_frames, 30, Fraction(1000 * k, 30), lab))
        by_hand = _shifted(sparse, pred, source)
        np.testing.assert_array_equal(streamed.joints2d[lab], by_hand.joints2d[lab])
        ours = TASK.values([sparse], [streamed])
        assert ours == pytest.approx(TASK.values([sparse], [by_hand]), abs=1e-12)
        assert ours["oks_ap"] < TASK.values([sparse], [pred])["oks_ap"]
    with pytest.raises(ConfigError, match="labels only some frames"):   # an output of an unlabelled frame
        TASK.stream(sparse, pred, schedule(ep.num_frames, 30, 20))


def test_other_tasks_are_refused():
    ep, pred = _video()
    from bench.tasks import task_impl

    with pytest.raises(ConfigError, match="not implemented yet"):
        task_impl("action").stream(ep, pred, np.zeros(ep.num_frames, np.int64))


def _deadline(stem: str, latencies: str, model: str, out):
    """``bench deadline`` on one committed record into ``out``: the record and the JSON it wrote."""
    from bench.cli import main
    from bench.report.deadline import doc_name
    from bench.run.store import DEFAULT_STORE, Store

    rec = Store(DEFAULT_STORE).get(stem)
    assert main(["deadline", str(DEFAULT_STORE / "records" / f"{stem}.json"), "--latencies", latencies,
                 "--model", model, "--out", str(out)]) == 0
    return rec, json.loads((out / f"{doc_name(rec.key.task)}.json").read_text())


def test_bench_deadline_on_a_stored_cell(tmp_path, capsys):
    """The committed mean-pose cell on dance-sim: latency 0 gives its record's oks_ap, the curve falls with
    latency, the JSON states every point and the plot is written."""
    rec, doc = _deadline("keypoints2d__dance-sim__random-80-20__mean-pose__seed0", "0,100,400", "fixed:67", tmp_path)
    (c,) = doc["curves"]
    ap = c["values"]["oks_ap"]
    assert ap[0] == pytest.approx(next(m.value for m in rec.metrics if m.name == "oks_ap"), abs=1e-12)
    assert ap[0] > ap[1] > ap[2] and c["model_ms"] == 67.0 and ap[1] < c["at_model"]["oks_ap"] < ap[0]
    assert c["staleness_ms"][0] == 0.0 and doc["provenance"]["git_sha"]
    assert (tmp_path / "deadline__keypoints2d__dance-sim__random-80-20.png").stat().st_size > 1000
    assert "streaming oks_ap" in capsys.readouterr().out


def test_bench_deadline_refuses_still_images_in_one_line(capsys):
    from bench.cli import main
    from bench.run.store import DEFAULT_STORE

    rc = main(["deadline", str(DEFAULT_STORE / "records" / "keypoints2d__coco__val__blazepose__seed0.json")])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error:") and "still images" in err and err.count("\n") == 1


def test_the_committed_deadline_curves_start_at_their_records_offline_scores():
    """leaderboards/analysis/deadline*.json (bench deadline over the store, per task) agree with the store they
    were drawn from: each curve's latency-0 point is its record's own value; rescoring a record without redrawing
    fails here. So does early_action.json at 100 % of each sequence."""
    from bench.run.store import DEFAULT_STORE, Store

    analysis = DEFAULT_STORE.parent / "analysis"
    store = Store(DEFAULT_STORE)
    docs = sorted(analysis.glob("deadline*.json")) + sorted(analysis.glob("early_action.json"))
    assert {p.name for p in docs} >= {"deadline.json", "deadline_tracking.json", "deadline_fusion.json",
                                      "early_action.json"}
    for path in docs:
        doc = json.loads(path.read_text())
        assert doc["curves"], path.name
        for c in doc["curves"]:
            rec = store.get(c["record"])
            assert rec is not None, c["record"]
            at = 0 if "latencies_ms" in c else len(c["fractions"]) - 1
            assert (c["latencies_ms"][0] == 0) if "latencies_ms" in c else (c["fractions"][-1] == 1)
            own = {m.name: m.value for m in rec.metrics}
            for name, values in c["values"].items():
                if name in own:
                    assert values[at] == pytest.approx(own[name], abs=1e-12), (path.name, c["record"], name)
            assert c["offline"] == own[c["primary"]]


def test_started_frames_are_the_schedules_inputs():
    # the 1.5 s example above: frames 0, 1, 3, 4, 6, 7 are used; 9 starts at 9.0 and finishes after the video
    assert started(10, 1, 1500).tolist() == [0, 1, 3, 4, 6, 7, 9]
    assert started(5, 30, 0).tolist() == [0, 1, 2, 3, 4]
    used = schedule(40, 30, 100)
    assert set(used[used >= 0]) <= set(started(40, 30, 100).tolist())


def test_frame_subset_expand_and_hold_rows():
    ep, pred = _video(t_n=10)
    sub = frame_subset(ep, np.array([0, 4, 7]))
    assert sub.num_frames == 3 and sub.id == ep.id
    np.testing.assert_array_equal(sub.joints2d, ep.joints2d[[0, 4, 7]])
    np.testing.assert_array_equal(sub.track_ids, ep.track_ids[[0, 4, 7]])
    assert frame_subset(ep, np.arange(10)) is ep
    with pytest.raises(ConfigError, match="increasing"):
        frame_subset(ep, np.array([4, 2]))
    part = Prediction(ep.id, joints2d=pred.joints2d[[0, 4, 7]], track_ids=np.array([[0, 1], [0, 1], [1, 0]]))
    full = expand_rows(part, np.array([0, 4, 7]), 10)
    assert full.joints2d.shape[0] == 10 and np.isnan(full.joints2d[1]).all() and full.track_ids[1].tolist() == [-1, -1]
    held = hold_rows(full, np.array([-1, 0, 0, 0, 0, 4, 4, 4, 7, 7]))
    assert np.isnan(held.joints2d[0]).all() and held.track_ids[0].tolist() == [-1, -1]
    np.testing.assert_array_equal(held.joints2d[6], pred.joints2d[4])
    assert held.track_ids[9].tolist() == [1, 0]


def test_tracking_deadline_reruns_the_tracker_on_the_frames_it_started_on(tmp_path):
    """The committed pose-tracker cell on dance-sim, streamed by re-running it: at latency 0 every value is the
    record's own; at 100 ms (exactly 3 frames at 30 fps) the tracker sees frames 0, 3, 6, ... only, and frame i
    holds the output of frame 3 * floor(i / 3) - 3: built here by hand from a run on those frames."""
    from bench.methods.pose_tracker import PoseTracker, PoseTrackerConfig
    from bench.run.runner import prepared_episodes
    from bench.tasks.tracking import TrackingTask

    rec, doc = _deadline("tracking__dance-sim__random-80-20__pose-tracker__seed0", "0,100", "fixed:100", tmp_path)
    (c,) = doc["curves"]
    own = {m.name: m.value for m in rec.metrics}
    for name in ("mota_joint", "mota", "idf1", "hota"):
        assert c["values"][name][0] == pytest.approx(own[name], abs=1e-12), name
    episodes = [ep for ep in prepared_episodes(rec) if not ep.condition]
    assert {ep.fps for ep in episodes} == {30.0}
    tracker = PoseTracker(PoseTrackerConfig(**rec.config), seed=0)
    by_hand = []
    for ep in episodes:
        seen = np.arange(0, ep.num_frames, 3)
        sub = Episode(**{**{f: getattr(ep, f) for f in ep.__dataclass_fields__},
                         **{f: getattr(ep, f)[seen] for f in ("joints2d", "boxes", "track_ids") if getattr(ep, f) is not None}})
        (p,) = tracker.predict([sub])
        t = np.arange(ep.num_frames)
        m = np.where(t >= 3, t // 3 - 1, -1)                # row of the sub-run whose output frame t holds
        j = np.where((m >= 0)[:, None, None, None], p.joints2d[np.maximum(m, 0)], np.nan)
        ids = np.where((m >= 0)[:, None], p.track_ids[np.maximum(m, 0)], -1)
        by_hand.append(Prediction(ep.id, joints2d=j, track_ids=ids))
    want = TrackingTask().values(episodes, by_hand)
    for name in ("mota_joint", "mota", "idf1"):
        assert c["values"][name][1] == pytest.approx(want[name], abs=1e-12), name
    assert c["values"]["mota"][1] < c["values"]["mota"][0]            # stale tracks are off the moving dancers
    assert (tmp_path / "deadline__tracking__dance-sim__random-80-20.png").stat().st_size > 1000


def test_fusion_hold_last_a_frame_late_is_its_output_scored_against_the_next_frames_truth(tmp_path):
    """Fusion streams from the stored predictions (a causal filter has consumed every queued sample by its next
    step): hold-last at just under a frame of compute time uses, at each frame, its offline output for the frame
    before, i.e. every input is one frame older; built here by hand and scored. Past the 1 s of history the curve
    has no point."""
    from bench.report.deadline import deadline_curve
    from bench.run.runner import prepared_episodes
    from bench.run.store import DEFAULT_STORE, Store
    from bench.tasks.fusion import FusionTask

    store = Store(DEFAULT_STORE)
    stem = "fusion__aistpp__all__hold-last__seed0"
    rec = store.get(stem)
    c = deadline_curve(DEFAULT_STORE / "records" / f"{stem}.json", store, (0.0, 33.3, 2000.0))
    own = {m.name: m.value for m in rec.metrics}
    assert c.values["mpjpe@100ms"][0] == pytest.approx(own["mpjpe@100ms"], abs=1e-12)
    episodes = prepared_episodes(rec)
    by_id = {p.episode_id: p for p in store.load_predictions(rec)}
    late = [Prediction(ep.id, joints3d=np.concatenate([np.full_like(by_id[ep.id].joints3d[:1], np.nan),
                                                       by_id[ep.id].joints3d[:-1]])) for ep in episodes]
    want = FusionTask().values(episodes, late)
    for name in ("mpjpe@100ms", "mpjpe@400ms", "mpjpe_abs@100ms"):
        assert c.values[name][1] == pytest.approx(want[name], abs=1e-12), name
    assert c.values["mpjpe@100ms"][1] > c.values["mpjpe@100ms"][0]
    assert np.isnan(c.values["mpjpe@100ms"][2])                   # 2 s of compute: no output in the scored frames


def test_bench_deadline_task_without_streaming_is_one_error_line(capsys):
    from bench.cli import main

    assert main(["deadline", "--task", "action"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --task action") and "not implemented" in err and err.count("\n") == 1
