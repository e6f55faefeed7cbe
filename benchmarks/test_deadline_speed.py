"""Deadline curve cost: a curve of 10 latencies over a stored keypoint cell against one offline scoring of it.

The cell is the committed MC-HRNet-AM run on dance-sim (10 test videos x 207 frames, 2 people). The offline side
is what ``bench run`` and ``bench rescore`` pay to score it (``Keypoints2DTask.score``: COCO evaluation with its
bootstrap CIs); the curve side is ``bench deadline``'s work for the same cell, the predictions streamed and scored
at each of :data:`bench.tasks.streaming.DEFAULT_LATENCIES_MS` (no CIs: a curve is read point against point). Both
read the same prepared episodes and stored predictions, loaded once outside the timing. The curve's point at
latency 0 must equal the offline score.
Run: ``.venv/bin/python -m pytest benchmarks/test_deadline_speed.py --benchmark-only -s``.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.run.runner import prepared_episodes
from bench.run.store import DEFAULT_STORE, Store
from bench.tasks import task_impl
from bench.tasks.base import RESAMPLE_SEED
from bench.tasks.streaming import DEFAULT_LATENCIES_MS, schedule

STEM = "keypoints2d__dance-sim__random-80-20__mc-hrnet-am__seed0"


def test_deadline_curve_costs_less_than_two_offline_scorings(benchmark, perf, timings) -> None:
    store = Store(DEFAULT_STORE)
    rec = store.get(STEM)
    task = task_impl("keypoints2d")
    episodes = [ep for ep in prepared_episodes(rec) if not ep.condition]
    by_id = {p.episode_id: p for p in store.load_predictions(rec)}
    preds = [by_id[ep.id] for ep in episodes]

    def curve() -> list[dict[str, float]]:
        out = []
        for lat in DEFAULT_LATENCIES_MS:
            streamed = [task.stream(ep, p, schedule(ep.num_frames, ep.fps, lat)) for ep, p in zip(episodes, preds)]
            out.append(task.values(episodes, streamed))
        return out

    def offline():
        return task.score(episodes, preds, RESAMPLE_SEED)

    first = curve()
    scored = {m.name: m.value for m in offline()}
    assert first[0]["oks_ap"] == pytest.approx(scored["oks_ap"], abs=1e-12)
    assert first[-1]["oks_ap"] < first[0]["oks_ap"]
    t_offline = float(np.median(timings(offline, 3)))
    benchmark.pedantic(curve, rounds=3, iterations=1)
    if benchmark.stats is None:
        return
    t_curve = benchmark.stats.stats.median
    ratio = t_curve / t_offline
    print(f"\ndeadline curve of {len(DEFAULT_LATENCIES_MS)} latencies {t_curve * 1e3:,.0f} ms, one offline scoring "
          f"{t_offline * 1e3:,.0f} ms: {ratio:.2f}x (goal < 2x)")
    perf.figure("scoring.deadline_curve_vs_offline", ratio, unit="x one offline scoring", better="lower", goal=2.0,
                section="scoring",
                what=f"a deadline curve of {len(DEFAULT_LATENCIES_MS)} latencies over a stored keypoint cell "
                     "(dance-sim, 10 videos x 207 frames), streamed and scored at each",
                reference=f"one offline scoring of the same cell with its bootstrap CIs: {t_offline * 1e3:,.0f} ms",
                detail={"curve_ms": t_curve * 1e3, "offline_ms": t_offline * 1e3})
