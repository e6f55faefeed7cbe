"""A stored run's outputs as a streaming method would have them (:mod:`bench.tasks.streaming`), and streaming cells.

:class:`Streamer` holds what streaming one record needs, built once: the episodes the task streams (not robustness
copies) and either the stored per-frame predictions or, for a stateful task, the method rebuilt as its cell made
it (:func:`bench.run.runner.rerunner`). :meth:`Streamer.at` gives the streamed predictions at one per-step compute
time; a deadline curve (:mod:`bench.report.deadline`) calls it at every latency of its grid.

A streaming cell (``bench run ... --stream MODEL``, or ``Cell(stream=MODEL)`` in a suite) is the offline cell
(run first where the store lacks it) streamed at the latency its model gives (``measured``: the offline record's
own median step time; ``fixed:MS``; ``scaled:K``) and scored by the task's own ``score``, CIs included. Its key is
the offline cell's with ``stream`` set to the model, its record ``<offline stem>__stream-<model>``
(:func:`bench.run.store.stream_suffix`); it stores the
streamed predictions and, in ``extras["streaming"]``, the model, the per-step time used, the mean staleness of the
outputs used and the offline record it streams.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from bench.core.errors import ConfigError
from bench.core.provenance import collect
from bench.core.types import Episode, Prediction, RunRecord
from bench.run.store import Store
from bench.tasks import task_impl
from bench.tasks.base import RESAMPLE_SEED
from bench.tasks.streaming import (LatencyModel, TooLate, expand_rows, frame_subset, schedule,
                                   schedule_and_started, staleness_ms)

__all__ = ["Streamer", "measured_ms", "stream_record"]


class Streamer:
    """What streaming ``record`` needs, built once (module doc): ``episodes``, the ones the task streams, and
    either ``predict`` (a stateful task: the method rebuilt as its cell made it, :func:`bench.run.runner.rerunner`)
    or the record's stored predictions. Refuses tasks that are not streamed, still images, single-frame videos and
    stored predictions that lack an episode. :func:`bench.run.runner.streamer` builds one for a stored record."""

    def __init__(self, record: RunRecord, store: Store, episodes: Sequence[Episode],
                 predict: Callable[[Sequence[Episode]], list[Prediction]] | None = None):
        k = record.key
        self.record, self.task = record, task_impl(k.task)
        if self.task.streaming is None:
            raise ConfigError(f"streaming evaluation of the {k.task} task is not implemented yet (keypoints2d and "
                              "fusion are streamed from stored predictions, tracking by re-running its methods)")
        self.episodes = [ep for ep in episodes if self.task.streamed(ep)]
        self._predict = predict
        if predict is None:
            by_id = {p.episode_id: p for p in store.load_predictions(record)}
            missing = [ep.id for ep in self.episodes if ep.id not in by_id]
            if missing:
                raise ConfigError(f"{k.task} record {k.method} on {k.dataset}: no stored prediction for "
                                  f"episode {missing[0]!r}")
            self._stored = [by_id[ep.id] for ep in self.episodes]
        stills = [ep.id for ep in self.episodes if not ep.fps or ep.fps <= 0]
        if stills:
            raise ConfigError(f"{k.dataset} is a set of still images (episode {stills[0]!r} has no frame rate): "
                              "a deadline curve needs video")
        if all(ep.num_frames < 2 for ep in self.episodes):
            raise ConfigError(f"every {k.dataset} video of this cell has a single frame (the labelled one): "
                              "nothing arrives before it, so no output is ever ready in time")

    def at(self, latency_ms: float) -> tuple[list[Prediction], float]:
        """The streamed predictions of :attr:`episodes` at a per-step time of ``latency_ms``, and the mean age of
        the outputs used (ms, over frames that have one); raises ``TooLate`` where the task has no output in
        time for a scored frame (with the staleness as its ``staleness_ms``)."""
        eps = self.episodes
        if self._predict is not None:
            plans = {ep.id: schedule_and_started(ep.num_frames, ep.fps, latency_ms, self.task.startable(ep))
                     for ep in eps}
            used = {i: u for i, (u, _) in plans.items()}
            outs = self._predict([frame_subset(ep, plans[ep.id][1]) for ep in eps])
            rows = [expand_rows(p, plans[ep.id][1], ep.num_frames) for ep, p in zip(eps, outs)]
        else:
            used = {ep.id: schedule(ep.num_frames, ep.fps, latency_ms, self.task.startable(ep)) for ep in eps}
            rows = self._stored
        ages = [a for a in (staleness_ms(used[ep.id], ep.fps) for ep in eps) if np.isfinite(a)]
        stale = float(np.mean(ages)) if ages else float("nan")
        try:
            return [self.task.stream(ep, p, used[ep.id]) for ep, p in zip(eps, rows)], stale
        except TooLate as exc:
            exc.staleness_ms = stale          # the schedule's staleness, for a curve that has no point here
            raise


def measured_ms(record: RunRecord) -> float | None:
    """The record's median per-step time (ms), where it has one."""
    v = getattr(record.latency, "p50_ms", None)
    return float(v) if isinstance(v, (int, float)) and np.isfinite(v) and v >= 0 else None


def stream_record(streamer: Streamer, offline_stem: str, stem: str, model: LatencyModel, store: Store, *,
                  t_start: float | None = None) -> tuple[RunRecord, Path]:
    """Stream the stored offline run of ``streamer`` at ``model``'s per-step time, score it and store the streaming
    cell's record and predictions as ``stem`` (module doc)."""
    t0 = time.perf_counter() if t_start is None else t_start
    offline = streamer.record
    ms = model.resolve(measured_ms(offline))
    preds, stale = streamer.at(ms)
    episodes: Sequence[Episode] = streamer.episodes
    task = streamer.task
    metrics = task.score(episodes, preds, RESAMPLE_SEED)
    extras = {**task.extras(episodes, preds),
              "streaming": {"model": model.label, "latency_ms": ms, "staleness_ms": stale,
                            "offline_record": offline_stem, "episodes": len(episodes),
                            "offline": {m.name: m.value for m in offline.metrics}}}
    provenance = {**collect(time.perf_counter() - t0), "offline_provenance": dict(offline.provenance)}
    record = replace(offline, key=replace(offline.key, stream=model.label), metrics=tuple(metrics),
                     provenance=provenance, predictions=store.write_predictions(stem, preds), extras=extras,
                     n_episodes=len(episodes))
    return record, store.write_record(stem, record)
