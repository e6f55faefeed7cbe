"""Streaming evaluation: how good the method's picture is at the moment it must be used, given its compute time.

The protocol is streaming perception's (Li, Wang and Ramanan, "Towards Streaming Perception", ECCV 2020):
frames arrive at the dataset's rate, frame ``i`` at ``i / fps``; whenever the method is free it starts on the
newest frame that has arrived (waiting for the next one when it has already done the newest); its output for a
frame is available ``latency`` after it started, so a busy method skips the frames that arrive meanwhile. At
the arrival of every ground-truth frame ``i`` the score uses the newest output available by then (finished at or
before ``i / fps``), which is the output of an earlier frame :func:`schedule` names; before the first output
there is none (a miss). Latency 0 is the offline score: every frame's output is ready when it arrives.

For a per-frame method (its output for a frame depends on that frame alone: top-down keypoints) the streaming
prediction follows from the stored per-frame predictions, so a whole deadline curve is computed without running
the method again (:meth:`bench.tasks.base.TaskBase.stream`). The output for frame ``j`` stands for frame ``i``
person by person: the person of track ``k`` at frame ``i`` gets what was predicted for track ``k`` at ``j``
(nothing where ``k`` was not in frame ``j``); without track ids, slot by slot.

Times are exact: the frame rate and latencies are rationals (:class:`fractions.Fraction`) so a latency of exactly
``k`` frames gives exactly the predictions shifted by ``k`` frames, with no rounding at the ties.

Latency models (:class:`LatencyModel`): ``measured`` (the cell's own median per-step time, ``latency.p50_ms`` in
its record: one real-time step at batch 1 on one thread on the machine that ran it), ``fixed:MS`` and
``scaled:K`` (measured x K, e.g. for a slower robot computer). A constant per-step time is used: the records keep
the median and p95 of the per-step timings, not every timing.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from bench.core.errors import ConfigError

__all__ = ["LatencyModel", "schedule", "staleness_ms", "DEFAULT_LATENCIES_MS"]

# the deadline curve's grid (ms), 10 points: 0 (offline), about one to four frames at 30 fps, then up to a second
DEFAULT_LATENCIES_MS = (0.0, 33.0, 67.0, 100.0, 133.0, 200.0, 300.0, 400.0, 600.0, 1000.0)


@dataclass(frozen=True, slots=True)
class LatencyModel:
    """A per-step compute time: ``measured``, ``fixed:MS`` or ``scaled:K`` (see the module doc)."""

    kind: str
    value: float = 1.0

    @classmethod
    def parse(cls, spec: str) -> LatencyModel:
        text = str(spec).strip()
        if text == "measured":
            return cls("measured")
        kind, _, arg = text.partition(":")
        if kind in ("fixed", "scaled") and arg:
            try:
                v = float(arg)
            except ValueError:
                v = float("nan")
            if np.isfinite(v) and v >= 0:
                return cls(kind, v)
        raise ConfigError(f"latency model {spec!r}: expected 'measured', 'fixed:MS' or 'scaled:K' (MS, K numbers "
                          ">= 0)")

    @property
    def label(self) -> str:
        return "measured" if self.kind == "measured" else f"{self.kind}:{self.value:g}"

    def resolve(self, measured_ms: float | None) -> float:
        """The per-step time in ms, given the cell's measured median (needed for ``measured`` and ``scaled``)."""
        if self.kind == "fixed":
            return self.value
        if measured_ms is None or not np.isfinite(measured_ms) or measured_ms < 0:
            raise ConfigError(f"latency model {self.label} needs the cell's measured per-step time, which its "
                              "record does not have (latency.p50_ms)")
        return measured_ms * (self.value if self.kind == "scaled" else 1.0)


def _rational(x: float | Fraction | str, what: str) -> Fraction:
    try:
        f = Fraction(str(x)) if not isinstance(x, Fraction) else x
    except (ValueError, ZeroDivisionError):
        raise ConfigError(f"{what}: expected a number, got {x!r}") from None
    if f < 0:
        raise ConfigError(f"{what}: expected >= 0, got {x!r}")
    return f


def schedule(n_frames: int, fps: float | Fraction | str, latency_ms: float | Fraction | str) -> np.ndarray:
    """``(n_frames,)`` int: for each frame, the frame whose output is the newest available at its arrival (-1:
    no output yet). The method starts on frame 0 at its arrival; after finishing at ``f`` it starts on the newest
    frame arrived by ``f`` that it has not done, or waits for the next arrival (module doc)."""
    rate = _rational(fps, "frame rate")
    if rate <= 0:
        raise ConfigError(f"streaming needs a video frame rate > 0, got {fps!r} (still images have no stream)")
    lat = _rational(latency_ms, "latency (ms)") / 1000                       # seconds
    used = np.full(int(n_frames), -1, dtype=np.int64)
    if n_frames <= 0:
        return used
    # finished outputs in order: (finish time, frame); both increase, so a pointer walks them with the frames
    done: list[tuple[Fraction, int]] = []
    start_frame, start = 0, Fraction(0)
    while start_frame < n_frames:
        finish = start + lat
        done.append((finish, start_frame))
        # the newest frame arrived by `finish` (arrival i / rate <= finish), at least the next one
        newest = int(finish * rate)                                          # floor: exact for Fractions
        nxt = max(newest, start_frame + 1)
        start_frame, start = nxt, max(finish, Fraction(nxt) / rate)
    k, current = 0, -1
    for i in range(int(n_frames)):
        t = Fraction(i) / rate
        while k < len(done) and done[k][0] <= t:
            current = done[k][1]
            k += 1
        used[i] = current
    return used


def staleness_ms(used: np.ndarray, fps: float) -> float:
    """Mean age (ms) of the output used at each frame that has one: ``(i - used[i]) / fps``; NaN without any."""
    used = np.asarray(used)
    ok = used >= 0
    if not ok.any():
        return float("nan")
    return float(np.mean(np.flatnonzero(ok) - used[ok]) * 1000.0 / float(fps))
