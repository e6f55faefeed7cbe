"""The on-line mode of paper 002 section 4.2: an activity detector, then the gesture classifier.

- **Activity detector (AD node).** Per frame, an activity score: the fraction of pixels of the downsampled
  grey frame whose absolute difference with the previous frame exceeds ``diff_threshold`` grey levels. The
  score is thresholded (``on`` to start, ``off`` to stop, after ``hangover`` quiet frames); segments shorter
  than ``min_frames`` are rejected ("small spontaneous movements of the user are not processed").
- **Gesture classifier (GC node).** Frames are downsampled by 2 in space and time (the fitted model's
  ``input_scale`` / ``frame_step``; the small config is exactly that). The node caches recent frames; when the
  AD signals a start, dense-trajectory extraction begins at the segment's first frame and runs while the
  segment lasts; at its end the trajectories are encoded and classified by the fitted model.

:func:`measure_online_fps` streams frames through both nodes and reports frames per second (the paper: about
20 fps on an Intel i7). The paper's ROS transport is out of scope: the two nodes are called in-process.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from bench.methods.dense_traj.tracking import DenseTracker, Trajectories, _concat, _cv2
from bench.core.errors import ConfigError

__all__ = ["ActivityConfig", "ActivityDetector", "Detection", "OnlineRecognizer", "measure_online_fps"]


@dataclass(frozen=True, slots=True)
class ActivityConfig:
    diff_threshold: float = 15.0     # grey levels: a pixel is "active" above this frame difference
    on: float = 0.004                # activity score (active fraction) that starts a segment
    off: float = 0.002               # score below which the segment may end
    hangover: int = 5                # processed frames below ``off`` before the segment ends
    min_frames: int = 10             # processed frames; shorter segments are rejected

    def __post_init__(self) -> None:
        if not (0 <= self.off <= self.on <= 1):
            raise ConfigError(f"ActivityConfig: expected 0 <= off <= on <= 1, got off={self.off}, on={self.on}")
        for name in ("hangover", "min_frames"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 0):
                raise ConfigError(f"ActivityConfig.{name} must be an int >= 0, got {v!r}")


class ActivityDetector:
    """Frame-by-frame activity score with hysteresis. :meth:`update` returns "start", "end" or None."""

    def __init__(self, config: ActivityConfig = ActivityConfig()):
        self.config = config
        self.prev: np.ndarray | None = None
        self.active = False
        self.quiet = 0
        self.score = 0.0

    def update(self, grey: np.ndarray) -> str | None:
        c = self.config
        g = np.asarray(grey, np.float32)
        self.score = 0.0 if self.prev is None else float((np.abs(g - self.prev) > c.diff_threshold).mean())
        self.prev = g
        if not self.active:
            if self.score >= c.on:
                self.active, self.quiet = True, 0
                return "start"
            return None
        self.quiet = self.quiet + 1 if self.score < c.off else 0
        if self.quiet > c.hangover:
            self.active = False
            return "end"
        return None


@dataclass(frozen=True, slots=True)
class Detection:
    start: int              # original frame index of the segment's first frame
    end: int                # original frame index of its last frame
    label: str
    scores: np.ndarray      # (C,) one-vs-all SVM scores in the model's class order


class OnlineRecognizer:
    """AD node + GC node around a fitted :class:`~bench.methods.dense_traj.method.DenseTrajectories`.

    ``push(frame)`` takes the next original frame (BGR or grey, any size the model was trained at) and returns
    a :class:`Detection` when a segment ends, else None. Call :meth:`flush` at the end of the stream.
    """

    def __init__(self, model, activity: ActivityConfig = ActivityConfig(), cache: int = 8):
        model._check()
        self.model = model
        self.detector = ActivityDetector(activity)
        self.cache: deque[tuple[int, np.ndarray]] = deque(maxlen=cache)   # recent processed grey frames
        self.index = -1                                                  # original frame index
        self.tracker: DenseTracker | None = None
        self.parts: list[Trajectories] = []
        self.seg_start = 0
        self.processed = 0

    def _grey(self, frame: np.ndarray) -> np.ndarray:
        cv2 = _cv2()
        f = np.asarray(frame)
        g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) if f.ndim == 3 else f
        s = self.model.config.input_scale
        if s != 1.0:
            g = cv2.resize(g, (max(1, int(round(g.shape[1] * s))), max(1, int(round(g.shape[0] * s)))),
                           interpolation=cv2.INTER_AREA)
        return g.astype(np.float32)

    def push(self, frame: np.ndarray) -> Detection | None:
        self.index += 1
        cfg = self.model.config
        if self.index % cfg.frame_step:
            return None                                                  # temporal downsampling
        self.processed += 1
        g = self._grey(frame)
        width = np.asarray(frame).shape[1]
        event = self.detector.update(g)
        self.cache.append((self.index, g))
        out = None
        if event == "start":
            # the segment starts where activity began: feature extraction from the cached frames on
            self.tracker = DenseTracker(cfg.track_params(), g.shape[1], g.shape[0], to_original=width / g.shape[1],
                                        frame_step=cfg.frame_step)
            back = list(self.cache)[-2:]                                 # the frame before the change and this one
            self.seg_start = back[0][0]
            self.parts = [self.tracker.push(x) for _, x in back]
        elif self.tracker is not None:
            self.parts.append(self.tracker.push(g))
            if event == "end":
                out = self._finish()
        return out

    def _finish(self) -> Detection | None:
        cfg = self.model.config
        tracker, self.tracker = self.tracker, None
        if tracker is None or tracker.index < self.detector.config.min_frames:
            self.parts = []
            return None                                                  # too short: rejected
        traj = _concat([p for p in self.parts if len(p)], cfg.track_params())
        self.parts = []
        label, scores = self.model.classify_trajectories(traj)
        return Detection(self.seg_start, self.index, label, scores)

    def flush(self) -> Detection | None:
        """End an open segment at the end of the stream."""
        self.detector.active = False
        return self._finish() if self.tracker is not None else None


def measure_online_fps(model, frames: Iterable[np.ndarray], activity: ActivityConfig = ActivityConfig(),
                       repeats: int = 1) -> dict[str, object]:
    """Stream ``frames`` (original resolution, e.g. 320x240) through the on-line system ``repeats`` times.

    Returns input frames per second (wall clock, detection and classification included), the frames, the
    seconds and the detections ``[(start, end, label)]`` of the last pass.
    """
    frames = [np.asarray(f) for f in frames]
    if not frames:
        raise ConfigError("measure_online_fps needs at least one frame")
    dets: Sequence[Detection] = []
    t0 = time.perf_counter()
    for _ in range(repeats):
        rec = OnlineRecognizer(model, activity)
        found = [d for d in (rec.push(f) for f in frames) if d is not None]
        last = rec.flush()
        dets = found + ([last] if last is not None else [])
    seconds = time.perf_counter() - t0
    n = len(frames) * repeats
    return {"fps": n / seconds, "frames": n, "seconds": seconds,
            "size": [int(frames[0].shape[1]), int(frames[0].shape[0])],
            "detections": [(d.start, d.end, d.label) for d in dets]}
