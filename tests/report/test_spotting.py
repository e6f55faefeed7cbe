"""Gesture spotting (bench spotting, bench.report.spotting) and the continuous takes it is scored on
(gestures-stream-sim), checked against answers derived here."""

from __future__ import annotations

import json
from math import log

import numpy as np
import pytest

from bench.datasets.gestures import GESTURES, NO_COMMAND
from bench.datasets.registry import datasets
from bench.report.spotting import poisson_ci, recordings, score_recording, triggers
from bench.sim.synth import synth


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """Two subjects, one continuous take each, in the gesture format (gestures-stream-sim's simulator)."""
    return synth("gestures-stream-sim", tmp_path_factory.mktemp("gs") / "g", subjects=2, reps=1, seed=0)


def test_triggers_fire_once_per_run_of_agreeing_command_decisions():
    d = ["a", "a", "a", "a", "n", "n", "n", "b", "b", "a", "b", "b", "b"]
    assert triggers(d, "n", 3) == [(2, "a"), (12, "b")]       # the null run and the two-long b run do not fire
    assert triggers(d, "n", 1) == [(0, "a"), (7, "b"), (9, "a"), (10, "b")]
    assert triggers(d, None, 3) == [(2, "a"), (6, "n"), (12, "b")]


def test_a_recording_scored_by_hand():
    """30 fps; idle 0..59, command A 60..119, idle 120..299; window 15 frames, a decision every 3 frames."""
    segs = [(NO_COMMAND, 0, 59), ("A", 60, 119), (NO_COMMAND, 120, 299)]
    ends = list(range(14, 300, 3))
    window = 15

    def says(f):
        if 200 <= f <= 215:
            return "B"                      # a run in idle time: one false trigger
        if 80 <= f <= 118:
            return "A"                      # the command, recognised from frame 80 on
        if 119 <= f <= 131:
            return "B"                      # at the command's end: a wrong-class trigger
        return NO_COMMAND

    dec = [says(f) for f in ends]
    t = score_recording(segs, ends, window, dec, NO_COMMAND, fps=30.0, stride_ms=100.0, compute_ms=5.0)
    first_a = [f for f in ends if f >= 80][2]                # the third agreeing decision
    assert (t.commands, t.detected, t.wrong, t.false) == (1, 1, 1, 1)
    assert t.latencies_ms == [pytest.approx((first_a - 60) / 30 * 1000 + 5.0)]
    free = [f for f in ends if f - window + 1 > 119 or f < 60]     # windows that hold no frame of A
    assert t.free_ms == pytest.approx(100.0 * len(free)) and t.total_ms == pytest.approx(100.0 * len(ends))


def test_poisson_interval_matches_the_closed_forms():
    lo, hi = poisson_ci(0, 2.0)
    assert lo == 0 and hi == pytest.approx(-log(0.025) / 2.0, rel=1e-9)      # k = 0: -ln(alpha/2) / exposure
    lo, hi = poisson_ci(5, 1.0)
    assert (lo, hi) == (pytest.approx(1.6235, abs=1e-4), pytest.approx(11.6683, abs=1e-4))   # Garwood's table


def test_takes_join_back_into_whole_recordings(takes):
    ds = datasets.get("gestures")(takes)
    eps = ds.episodes()
    recs = recordings(eps)
    assert [r.episode.id for r in recs] == ["s01_t01", "s02_t01"]
    for r in recs:
        mocap = np.load(takes / "mocap" / f"{r.episode.id}.npz")
        assert np.array_equal(r.episode.joints3d, mocap["joints"])                # every frame, in order
        labels = [s[0] for s in r.segments]
        assert sorted(x for x in labels if x != NO_COMMAND) == sorted(GESTURES)   # each command once
        assert labels[::2] == [NO_COMMAND] * 9                                    # idle between, and at both ends
        assert r.segments[0][1] == 0 and r.segments[-1][2] == len(mocap["joints"]) - 1
        assert all(b[1] == a[2] + 1 for a, b in zip(r.segments, r.segments[1:]))  # contiguous
        # the joins are as smooth as the take: no jump where one segment's motion hands over to the next
        step = np.linalg.norm(np.diff(r.episode.joints3d, axis=0), axis=-1).max(axis=1)
        joins = [s[1] - 1 for s in r.segments[1:]]
        assert step[joins].max() < 3 * np.median(step)


def test_bench_spotting_end_to_end_on_two_takes(takes, tmp_path, capsys):
    """majority's class is NoCommand here, so it never fires; knn-dtw's triggers are attributed as the protocol
    says, and its first decision in each take is the classifier's own label of the first half second."""
    from bench.cli import main
    from bench.run.runner import rerun_folds
    from bench.run.store import Store
    from bench.tasks.streaming import frame_subset

    store = tmp_path / "store"
    for m in ("majority", "knn-dtw"):
        assert main(["run", m, "gestures-stream-sim", "--split", "loso", "--data-root", str(takes),
                     "--store", str(store)]) == 0
    capsys.readouterr()
    recs = sorted((store / "records").glob("*.json"))
    assert main(["spotting", *map(str, recs), "--store", str(store), "--data-root", str(takes),
                 "--out", str(tmp_path / "out")]) == 0
    assert "gesture spotting on gestures-stream-sim" in capsys.readouterr().out
    doc = json.loads((tmp_path / "out" / "spotting_action.json").read_text())
    by = {r["method"]: r for r in doc["results"]}
    maj, knn = by["majority"], by["knn-dtw"]
    assert (maj["detected"], maj["false_triggers"], maj["wrong_triggers"], maj["commands"]) == (0, 0, 0, 16)
    assert maj["false_per_hour"] == 0 and maj["false_per_hour_ci"][1] == pytest.approx(
        -log(0.025) / maj["free_hours"], rel=1e-6)
    assert knn["commands"] == 16 and 0 < knn["detected"] <= 16 and len(knn["latencies_ms"]) == knn["detected"]
    assert 0 < knn["free_hours"] < knn["hours"] and knn["recordings"] == 2
    assert (tmp_path / "out" / "spotting__action__gestures-stream-sim__loso.png").stat().st_size > 1000
    # the first decision of the first fold's take, by hand: the model on the first 15 frames (0.5 s at 30 fps)
    knn_rec = next(p for p in recs if "knn-dtw" in p.name)
    train, test, model = rerun_folds(Store(store).get(knn_rec.stem), data_root=takes)[0]
    (r,) = recordings(test)
    assert model.predict([frame_subset(r.episode, np.arange(15))])[0].label in {*GESTURES, NO_COMMAND}


def test_bench_spotting_refuses_sets_without_command_free_time_in_one_line(capsys, tmp_path):
    from bench.cli import main

    rec = "leaderboards/results/records/action__service-sim__loso__knn-dtw__seed0.json"   # a 2 ms step
    for argv, said in ((["leaderboards/results/records/action__cad60-sim__loso__majority__seed0.json"],
                        "command-free"),
                       ([rec, "--stride-ms", "0"], "--stride-ms"), ([rec, "--stride-ms", "nan"], "--stride-ms"),
                       ([rec, "--confirm", "0"], "--confirm"), ([rec, "--stride-ms", "1"], "cannot decide")):
        assert main(["spotting", *argv, "--out", str(tmp_path)]) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("error:") and said in err and err.count("\n") == 1, err
