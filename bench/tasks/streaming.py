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

On a sparsely labelled video (PoseTrack18 val labels some frames only, and the top-down protocol gives person
boxes on those alone) the method can start on the labelled frames only (:meth:`bench.tasks.base.TaskBase.startable`):
when free it starts on the newest labelled frame that has arrived, or waits for the next one.

Times are exact: the frame rate and latencies are rationals (:class:`fractions.Fraction`) so a latency of exactly
``k`` frames gives exactly the predictions shifted by ``k`` frames, with no rounding at the ties.

A stateful method (a tracker, whose output for a frame depends on the frames it saw before) is re-run instead,
on exactly the frames it would have started on (:func:`started`): :func:`frame_subset` is the episode as that
method sees it (the skipped frames are never read), its outputs for those frames are spread back over the
video's frames (:func:`expand_rows`), and at each frame the newest available one is held (:func:`hold_rows`).
The frames of such a sub-episode are unevenly spaced; a method that takes the frame rate for its time step
treats them as consecutive, as it would on a robot that drops frames.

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

__all__ = ["LatencyModel", "TooLate", "schedule", "started", "schedule_and_started", "staleness_ms", "frame_subset", "expand_rows", "hold_rows",
           "DEFAULT_LATENCIES_MS", "DEFAULT_FRACTIONS", "SPOTTING_STRIDE_MS", "SPOTTING_CONFIRM", "PER_FRAME"]

# the deadline curve's grid (ms), 10 points: 0 (offline), about one to four frames at 30 fps, then up to a second
DEFAULT_LATENCIES_MS = (0.0, 33.0, 67.0, 100.0, 133.0, 200.0, 300.0, 400.0, 600.0, 1000.0)
# early recognition's grid (bench.report.early): the share of each sequence observed, 10 % steps
DEFAULT_FRACTIONS = tuple(round(0.1 * k, 1) for k in range(1, 11))
# gesture spotting's defaults (bench.report.spotting): a decision every 100 ms, 3 agreeing fire a command
SPOTTING_STRIDE_MS = 100.0
SPOTTING_CONFIRM = 3


class TooLate(ConfigError):
    """At this compute time a scored frame has no usable output (the task's history is shorter): the curve has
    no point there."""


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


def _run(n_frames: int, fps: float | Fraction | str, latency_ms: float | Fraction | str,
         startable: np.ndarray | None = None) -> tuple[Fraction, list[tuple[Fraction, int]]]:
    """The frame rate and the method's outputs in order, ``(finish time, frame started on)`` (module doc); with
    ``startable`` (a frame mask) the method starts only on those frames."""
    rate = _rational(fps, "frame rate")
    if rate <= 0:
        raise ConfigError(f"streaming needs a video frame rate > 0, got {fps!r} (still images have no stream)")
    lat = _rational(latency_ms, "latency (ms)") / 1000                       # seconds
    frames = (np.arange(n_frames) if startable is None
              else np.flatnonzero(np.asarray(startable, dtype=bool)[:n_frames]))
    # finished outputs in order: (finish time, frame); both increase
    done: list[tuple[Fraction, int]] = []
    if not len(frames):
        return rate, done
    k = 0                                                                    # index into `frames`
    start = Fraction(int(frames[0])) / rate
    while k < len(frames):
        finish = start + lat
        done.append((finish, int(frames[k])))
        # the newest startable frame arrived by `finish` (arrival i / rate <= finish), at least the next one
        arrived = int(finish * rate)                                         # floor: exact for Fractions
        if arrived >= n_frames:                                              # the video is over
            break
        k = max(int(np.searchsorted(frames, arrived, side="right")) - 1, k + 1)
        if k < len(frames):
            start = max(finish, Fraction(int(frames[k])) / rate)
    return rate, done


def _used(n_frames: int, rate: Fraction, done: list[tuple[Fraction, int]]) -> np.ndarray:
    used = np.full(int(n_frames), -1, dtype=np.int64)
    k, current = 0, -1                    # a pointer walks the outputs with the frames
    for i in range(int(n_frames)):
        t = Fraction(i) / rate
        while k < len(done) and done[k][0] <= t:
            current = done[k][1]
            k += 1
        used[i] = current
    return used


def schedule(n_frames: int, fps: float | Fraction | str, latency_ms: float | Fraction | str,
             startable: np.ndarray | None = None) -> np.ndarray:
    """``(n_frames,)`` int: for each frame, the frame whose output is the newest available at its arrival (-1:
    no output yet). The method starts on frame 0 at its arrival; after finishing at ``f`` it starts on the newest
    frame arrived by ``f`` that it has not done, or waits for the next arrival (module doc). With ``startable``
    (a ``(n_frames,)`` mask) it can start only on those frames: a top-down method on a sparsely labelled video,
    whose person boxes exist on the labelled frames only."""
    return schedule_and_started(n_frames, fps, latency_ms, startable)[0]


def started(n_frames: int, fps: float | Fraction | str, latency_ms: float | Fraction | str,
            startable: np.ndarray | None = None) -> np.ndarray:
    """The frames the method starts on, in order: what a stateful method sees (every frame at latency 0; the
    last ones may finish after the video and never be used)."""
    return schedule_and_started(n_frames, fps, latency_ms, startable)[1]


def schedule_and_started(n_frames: int, fps: float | Fraction | str, latency_ms: float | Fraction | str,
                         startable: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`schedule` and :func:`started` of one run, computed once (a re-run needs both)."""
    rate, done = _run(int(n_frames), fps, latency_ms, startable)
    return _used(n_frames, rate, done), np.array([f for _, f in done], dtype=np.int64)


def staleness_ms(used: np.ndarray, fps: float) -> float:
    """Mean age (ms) of the output used at each frame that has one: ``(i - used[i]) / fps``; NaN without any."""
    used = np.asarray(used)
    ok = used >= 0
    if not ok.any():
        return float("nan")
    return float(np.mean(np.flatnonzero(ok) - used[ok]) * 1000.0 / float(fps))


# Episode fields holding one row per frame (what a sub-episode slices)
PER_FRAME = ("joints3d", "joints2d", "confidence", "boxes", "track_ids", "angles", "joints3d_true", "head_boxes",
             "labelled")


def frame_subset(episode, frames: np.ndarray):
    """``episode`` as a method that starts only on ``frames`` (increasing indices) sees it: every per-frame array
    and the frame reader restricted to those frames, in order; the episode itself when that is every frame.
    Sensor streams carry their own clocks and delays, which a subset cannot keep: refused."""
    from dataclasses import replace

    frames = np.asarray(frames, dtype=np.int64)
    t_n = episode.num_frames
    if frames.ndim != 1 or (np.diff(frames) <= 0).any() or (len(frames) and (frames[0] < 0 or frames[-1] >= t_n)):
        raise ConfigError(f"episode {episode.id!r}: expected increasing frame indices in 0..{t_n - 1}")
    if len(frames) == t_n:
        return episode
    if episode.streams:
        raise ConfigError(f"episode {episode.id!r} has sensor streams (fusion): re-running a filter on some of "
                          "their frames needs methods that read each sample's time stamp, which they do not yet")
    fields = {}
    for name in PER_FRAME:
        arr = getattr(episode, name)
        if arr is not None and np.asarray(arr).shape[:1] == (t_n,):
            fields[name] = np.asarray(arr)[frames]
    if episode.frames is not None:
        from bench.datasets.frames import FrameSubset

        fields["frames"] = FrameSubset(episode.frames, frames)
    return replace(episode, **fields)


_ARRAYS = ("joints3d", "joints2d", "scores", "track_ids", "angles", "angle_confidence")


def _empty_like(arr: np.ndarray, n: int) -> np.ndarray:
    fill = -1 if np.issubdtype(arr.dtype, np.integer) else np.nan
    return np.full((n, *arr.shape[1:]), fill, dtype=arr.dtype)


def _moved(prediction, n_out: int, n_in: int, dst: np.ndarray, src: np.ndarray, what: str):
    """``prediction`` with rows ``src`` of each array (``n_in`` rows expected) at rows ``dst`` of ``n_out`` empty
    rows (NaN, -1 track ids)."""
    from dataclasses import replace

    out = {}
    for name in _ARRAYS:
        arr = getattr(prediction, name)
        if arr is None:
            continue
        arr = np.asarray(arr)
        if arr.shape[0] != n_in:
            raise ConfigError(f"prediction for {prediction.episode_id!r}: {name} has {arr.shape[0]} rows, expected "
                              f"{n_in} ({what})")
        full = _empty_like(arr, n_out)
        full[dst] = arr[src]
        out[name] = full
    return replace(prediction, **out)


def expand_rows(prediction, frames: np.ndarray, n_frames: int):
    """A sub-episode's prediction (one row per frame of ``frames``) as rows of the whole video: row ``frames[m]``
    is its row ``m``; the frames the method never saw are empty (NaN, -1 track ids)."""
    frames = np.asarray(frames, dtype=np.int64)
    return _moved(prediction, n_frames, len(frames), frames, np.arange(len(frames)), "one per frame seen")


def hold_rows(prediction, used: np.ndarray):
    """At frame ``i`` the whole output of frame ``used[i]`` as it was (none where -1): what a stateful method's
    consumer holds between outputs."""
    used = np.asarray(used, dtype=np.int64)
    ok = np.flatnonzero(used >= 0)
    return _moved(prediction, len(used), len(used), ok, used[ok], "one per frame")
