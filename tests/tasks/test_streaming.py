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
from bench.tasks.streaming import LatencyModel, schedule, staleness_ms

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


def test_sparsely_labelled_videos_and_other_tasks_are_refused():
    ep, pred = _video()
    lab = np.zeros(ep.num_frames, bool)
    lab[::4] = True
    sparse = Episode(**{**{f: getattr(ep, f) for f in ep.__dataclass_fields__}, "labelled": lab})
    with pytest.raises(ConfigError, match="labels only some frames"):
        TASK.stream(sparse, pred, schedule(ep.num_frames, 30, 0))
    from bench.tasks import task_impl

    with pytest.raises(ConfigError, match="re-run"):
        task_impl("fusion").stream(ep, pred, np.zeros(ep.num_frames, np.int64))


def test_bench_deadline_on_a_stored_cell(tmp_path, capsys):
    """The committed mean-pose cell on dance-sim: latency 0 gives its record's oks_ap, the curve falls with
    latency, the JSON states every point and the plot is written."""
    from bench.cli import main
    from bench.run.store import DEFAULT_STORE, Store

    stem = "keypoints2d__dance-sim__random-80-20__mean-pose__seed0"
    rec = Store(DEFAULT_STORE).get(stem)
    assert main(["deadline", str(DEFAULT_STORE / "records" / f"{stem}.json"), "--latencies", "0,100,400",
                 "--model", "fixed:67", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "deadline.json").read_text())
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
    """leaderboards/analysis/deadline.json (bench deadline over the store) agrees with the store it was drawn from:
    each curve's latency-0 point is its record's own value; rescoring a record without redrawing fails here."""
    from bench.run.store import DEFAULT_STORE, Store

    path = DEFAULT_STORE.parent / "analysis" / "deadline.json"
    doc = json.loads(path.read_text())
    store = Store(DEFAULT_STORE)
    assert doc["curves"]
    for c in doc["curves"]:
        rec = store.get(c["record"])
        assert rec is not None, c["record"]
        assert c["latencies_ms"][0] == 0
        own = {m.name: m.value for m in rec.metrics}
        for name, values in c["values"].items():
            if name in own:
                assert values[0] == pytest.approx(own[name], abs=1e-12), (c["record"], name)
        assert c["offline"] == own[c["primary"]]
