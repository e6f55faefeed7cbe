"""Dense sampling, Farneback flow and trajectory tracking (paper 002 section 4; Wang et al., CVPR 2011).

Following the authors' release (``DenseTrack.cpp`` v1.2), for every spatial scale (``scales`` of them, factor
``1/sqrt(2)`` apart, as many as keep the image at least one ``patch`` wide):

1. *Dense sampling.* Points on a grid of spacing ``W = stride`` pixels (cell centres) are kept where the smaller
   eigenvalue of the 3x3 auto-correlation matrix exceeds ``quality`` times the frame's largest (homogeneous
   areas cannot be tracked). Sampling repeats every frame in grid cells that hold no tracked point.
2. *Tracking.* ``P_{t+1} = P_t + (M * w_t)(round(P_t))``: the Farneback flow ``w_t`` from frame t to t+1
   (``cv2.calcOpticalFlowFarneback`` with the release's parameters) filtered by the 3x3 median kernel ``M``,
   read at the rounded point. Points that leave the image are dropped.
3. *Descriptors* (see :mod:`.descriptors`) are read at frame t around ``P_t`` before the point moves on.
4. A trajectory ends after ``L = length`` frames (``L + 1`` points). *Pruning* (``IsValid``): static ones (the
   standard deviations of x and y both below ``min_var = sqrt(3)`` pixels), ones with a standard deviation above
   ``max_var = 50`` and erratic ones (one step above ``max_dis = 20`` pixels and above 70 % of the path length)
   are rejected; thresholds apply in pixels of the original frame.

:class:`DenseTracker` is streaming (one :meth:`DenseTracker.push` per frame), so the on-line mode and the
per-frame latency use the same code as :func:`extract`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from bench.methods.dense_traj.descriptors import (CHANNELS, TOTAL_BINS, cell_sums, frame_histograms,
                                                   normalise_frames, temporal_pool, trajectory_shape)
from bench.core.errors import ConfigError

__all__ = ["TrackParams", "Trajectories", "DenseTracker", "extract", "grey_frames", "num_scales"]

# DenseTrack.cpp: calcOpticalFlowFarneback(prev, next, flow, sqrt(2)/2, 5, 10, 2, 7, 1.5, GAUSSIAN)
FARNEBACK = dict(pyr_scale=math.sqrt(2) / 2, levels=5, winsize=10, iterations=2, poly_n=7, poly_sigma=1.5)


def _cv2():
    try:
        import cv2
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigError("dense trajectories need OpenCV: pip install 'hri-bench[vision]'") from None
    return cv2


@dataclass(frozen=True, slots=True)
class TrackParams:
    """Tracking and descriptor parameters; the defaults are Wang et al.'s."""

    stride: int = 5                      # W, grid spacing in pixels at every scale
    scales: int = 8                      # at most this many spatial scales (fewer when the image is small)
    scale_stride: float = math.sqrt(2)   # size ratio of neighbouring scales
    length: int = 15                     # L, frames per trajectory
    patch: int = 32                      # N, side of the descriptor volume in pixels at its scale
    nxy: int = 2                         # n_sigma, spatial cells per side
    nt: int = 3                          # n_tau, temporal cells
    quality: float = 0.001               # eigenvalue threshold, fraction of the frame's largest
    min_var: float = math.sqrt(3)        # pixels: static-trajectory threshold on the std of x and y
    max_var: float = 50.0                # pixels: upper bound on the std of x or y
    max_dis: float = 20.0                # pixels: erratic-step threshold
    min_flow: float = 0.4                # pixels/frame: HOF's zero bin
    median: bool = True                  # 3x3 median filter of the flow before reading it at the points

    def __post_init__(self) -> None:
        for name in ("stride", "scales", "length", "patch", "nxy", "nt"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                raise ConfigError(f"TrackParams.{name} must be an int >= 1, got {v!r}")
        if self.length < self.nt:
            raise ConfigError(f"TrackParams.length ({self.length}) must be at least nt ({self.nt})")
        if self.patch < self.nxy:
            raise ConfigError(f"TrackParams.patch ({self.patch}) must be at least nxy ({self.nxy})")
        if not self.scale_stride > 1.0:
            raise ConfigError(f"TrackParams.scale_stride must be > 1, got {self.scale_stride!r}")
        for name in ("quality", "min_var", "max_var", "max_dis", "min_flow"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ConfigError(f"TrackParams.{name} must be a number >= 0, got {v!r}")


@dataclass(frozen=True, slots=True, eq=False)
class Trajectories:
    """Valid trajectories of one video with their descriptors."""

    points: np.ndarray                  # (N, L + 1, 2) float32 x, y pixels of the original frame
    start: np.ndarray                   # (N,) int, frame index (original numbering) of the first point
    scale: np.ndarray                   # (N,) int, spatial scale it was tracked at (0 = finest)
    desc: dict[str, np.ndarray] = field(default_factory=dict)  # channel -> (N, D) float32 (traj, hog, hof, mbh)

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def select(self, mask: np.ndarray) -> "Trajectories":
        return Trajectories(self.points[mask], self.start[mask], self.scale[mask],
                            {k: v[mask] for k, v in self.desc.items()})

    @staticmethod
    def concat(parts: list["Trajectories"], length: int, dims: dict[str, int]) -> "Trajectories":
        if not parts:
            return Trajectories(np.zeros((0, length + 1, 2), np.float32), np.zeros(0, np.int64),
                                np.zeros(0, np.int64), {k: np.zeros((0, dims[k]), np.float32) for k in CHANNELS})
        return Trajectories(np.concatenate([p.points for p in parts]), np.concatenate([p.start for p in parts]),
                            np.concatenate([p.scale for p in parts]),
                            {k: np.concatenate([p.desc[k] for p in parts]) for k in CHANNELS})


def num_scales(width: int, height: int, params: TrackParams) -> int:
    """DenseTrack's InitPry: scales while the smaller side stays at least ``patch`` pixels, capped."""
    size, n = float(min(width, height)), 0
    while size >= params.patch:
        size /= params.scale_stride
        n += 1
    return max(1, min(params.scales, n))


class _Scale:
    """Tracked points of one scale: positions, paths and per-frame descriptor histograms."""

    def __init__(self, params: TrackParams, width: int, height: int, factor: float):
        self.w, self.h, self.factor = width, height, factor          # factor: this scale's pixel -> scale 0
        L, cells = params.length, params.nxy * params.nxy
        self.path = np.zeros((0, L + 1, 2), np.float32)               # positions at this scale
        self.hist = np.zeros((0, L, cells, TOTAL_BINS), np.float32)   # normalised per-frame cell histograms
        self.age = np.zeros(0, np.int64)                              # steps tracked so far
        self.start = np.zeros(0, np.int64)                            # processing-frame index of the first point

    def keep(self, mask: np.ndarray) -> None:
        self.path, self.hist, self.age, self.start = self.path[mask], self.hist[mask], self.age[mask], self.start[mask]

    def current(self) -> np.ndarray:
        return self.path[np.arange(len(self.age)), self.age]          # (N, 2)


class DenseTracker:
    """Streaming dense-trajectory extraction over grey frames of one fixed size.

    ``to_original``: pixels of the original frame per pixel of the frames pushed (e.g. 2 for half-size input);
    ``frame_step``: original frames per pushed frame (temporal subsampling), for the start indices.
    """

    def __init__(self, params: TrackParams, width: int, height: int, *, to_original: float = 1.0,
                 frame_step: int = 1):
        self.params = params
        self.width, self.height = int(width), int(height)
        self.to_original, self.frame_step = float(to_original), int(frame_step)
        n = num_scales(self.width, self.height, params)
        self.sizes = []
        for s in range(n):
            f = params.scale_stride ** s
            self.sizes.append((max(1, int(round(self.width / f))), max(1, int(round(self.height / f)))))
        self.scales = [_Scale(params, w, h, self.width / w) for w, h in self.sizes]
        self.prev: list[np.ndarray] | None = None
        self.index = 0                                                # processing frames pushed so far

    # -------------------------------------------------------------------------------------------- helpers
    def _pyramid(self, grey: np.ndarray) -> list[np.ndarray]:
        cv2 = _cv2()
        out = [grey]
        for w, h in self.sizes[1:]:
            out.append(cv2.resize(grey, (w, h), interpolation=cv2.INTER_LINEAR))
        return out

    def _sample(self, sc: _Scale, img: np.ndarray) -> None:
        """Add grid points in cells holding no tracked point, where the min eigenvalue passes the threshold."""
        cv2 = _cv2()
        p = self.params
        W = p.stride
        nx, ny = sc.w // W, sc.h // W
        if nx == 0 or ny == 0:
            return
        eig = cv2.cornerMinEigenVal(img, 3, 3)
        thresh = float(eig.max()) * p.quality
        occupied = np.zeros((ny, nx), bool)
        if len(sc.age):
            cur = sc.current()
            cx = np.clip((cur[:, 0] // W).astype(np.intp), 0, nx - 1)
            cy = np.clip((cur[:, 1] // W).astype(np.intp), 0, ny - 1)
            occupied[cy, cx] = True
        gy, gx = np.nonzero(~occupied)
        x, y = gx * W + W // 2, gy * W + W // 2
        ok = eig[y, x] > thresh
        x, y = x[ok], y[ok]
        m = len(x)
        if m == 0:
            return
        L, cells = p.length, p.nxy * p.nxy
        path = np.zeros((m, L + 1, 2), np.float32)
        path[:, 0, 0], path[:, 0, 1] = x, y
        sc.path = np.concatenate([sc.path, path])
        sc.hist = np.concatenate([sc.hist, np.zeros((m, L, cells, TOTAL_BINS), np.float32)])
        sc.age = np.concatenate([sc.age, np.zeros(m, np.int64)])
        sc.start = np.concatenate([sc.start, np.full(m, self.index, np.int64)])

    def _valid(self, pts: np.ndarray) -> np.ndarray:
        """DenseTrack's IsValid on (N, L + 1, 2) paths in original pixels: (N,) bool."""
        p = self.params
        std = pts.std(axis=1)                                           # (N, 2), population std as in the release
        step = np.linalg.norm(np.diff(pts, axis=1), axis=2)             # (N, L)
        length = step.sum(axis=1)
        static = (std[:, 0] < p.min_var) & (std[:, 1] < p.min_var)
        wild = (std[:, 0] > p.max_var) | (std[:, 1] > p.max_var)
        big = step.max(axis=1)
        erratic = (big > p.max_dis) & (big > 0.7 * length)
        return ~(static | wild | erratic)

    # ---------------------------------------------------------------------------------------------- step
    def push(self, grey: np.ndarray) -> Trajectories:
        """Process the next grey frame ``(height, width)`` (float32 or uint8); return trajectories it completed."""
        cv2 = _cv2()
        grey = np.asarray(grey, np.float32)
        if grey.shape != (self.height, self.width):
            raise ConfigError(f"expected a ({self.height}, {self.width}) grey frame, got {grey.shape}")
        pyr = self._pyramid(grey)
        p = self.params
        done: list[Trajectories] = []
        if self.prev is not None:
            for s, (sc, prev, cur) in enumerate(zip(self.scales, self.prev, pyr)):
                if not len(sc.age):
                    continue
                flow = cv2.calcOpticalFlowFarneback(prev, cur, None, flags=cv2.OPTFLOW_FARNEBACK_GAUSSIAN,
                                                    **FARNEBACK)                       # (h, w, 2) pixels/frame
                pos = sc.current()                                                     # (N, 2) at frame t
                integral = frame_histograms(prev, flow, p.min_flow)
                sums = cell_sums(integral, pos, sc.h, p.patch, p.nxy)                       # (N, cells, 33)
                rows = np.arange(len(sc.age))
                sc.hist[rows, sc.age] = normalise_frames(sums)
                tracked = flow
                if p.median:
                    tracked = np.stack([cv2.medianBlur(np.ascontiguousarray(flow[..., c]), 3) for c in (0, 1)], -1)
                xi = np.clip(np.round(pos[:, 0]).astype(np.intp), 0, sc.w - 1)
                yi = np.clip(np.round(pos[:, 1]).astype(np.intp), 0, sc.h - 1)
                new = pos + tracked[yi, xi]
                inside = (new[:, 0] > 0) & (new[:, 0] < sc.w) & (new[:, 1] > 0) & (new[:, 1] < sc.h)
                sc.age += 1
                sc.path[rows, sc.age] = new
                sc.keep(inside)
                full = sc.age >= p.length
                if full.any():
                    pts = sc.path[full] * np.float32(sc.factor * self.to_original)    # original pixels
                    ok = self._valid(pts)
                    if ok.any():
                        pts, hist = pts[ok], sc.hist[full][ok]
                        desc = temporal_pool(hist, p.nt)
                        desc["traj"] = trajectory_shape(pts)
                        start = sc.start[full][ok] * self.frame_step
                        done.append(Trajectories(pts.astype(np.float32), start, np.full(len(start), s, np.int64),
                                                 {k: desc[k] for k in CHANNELS}))
                    sc.keep(~full)
        self.index += 1
        for sc, img in zip(self.scales, pyr):
            self._sample(sc, img)
        self.prev = pyr
        return done[0] if len(done) == 1 else _concat(done, p)


def _concat(parts: list[Trajectories], p: TrackParams) -> Trajectories:
    from bench.methods.dense_traj.descriptors import channel_dims

    return Trajectories.concat(parts, p.length, channel_dims(p.length, p.nxy, p.nt))


def grey_frames(frames: Iterable[np.ndarray], *, input_scale: float = 1.0, frame_step: int = 1) -> np.ndarray:
    """Grey frames for tracking: (T', h, w) float32, every ``frame_step``-th frame resized by ``input_scale``.

    Colour frames (H, W, 3) are converted with OpenCV's BGR weights (the gestures adapter yields BGR); grey
    (H, W) frames pass through.
    """
    cv2 = _cv2()
    out = []
    for k, f in enumerate(frames):
        if k % frame_step:
            continue
        f = np.asarray(f)
        g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) if f.ndim == 3 else f
        if input_scale != 1.0:
            h, w = g.shape
            g = cv2.resize(g, (max(1, int(round(w * input_scale))), max(1, int(round(h * input_scale)))),
                           interpolation=cv2.INTER_AREA)
        out.append(g.astype(np.float32))
    if not out:
        raise ConfigError("expected at least one video frame, got none")
    return np.stack(out)


def extract(grey: np.ndarray, params: TrackParams, *, to_original: float = 1.0, frame_step: int = 1) -> Trajectories:
    """All valid trajectories of grey frames ``(T, h, w)`` with their Trajectory/HOG/HOF/MBH descriptors."""
    tracker = DenseTracker(params, grey.shape[2], grey.shape[1], to_original=to_original, frame_step=frame_step)
    parts = [tracker.push(g) for g in grey]
    return _concat([q for q in parts if len(q)], params)
