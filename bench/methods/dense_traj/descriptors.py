"""HOG, HOF and MBH along dense trajectories (paper 002 section 4; Wang et al., CVPR 2011 / IJCV 2013).

Each descriptor is computed in the ``N x N x L`` space-time volume around a trajectory (``N = 32`` pixels at the
trajectory's scale, ``L = 15`` frames), divided into the ``n_sigma x n_sigma x n_tau = 2 x 2 x 3`` grid. As in
the authors' release (``DenseTrack.cpp``) every frame's orientation histograms come from integral histograms:

- per pixel, the orientation of the gradient (HOG: of the grey image; MBHx / MBHy: of the x / y flow component)
  or of the flow itself (HOF) is split linearly between its two neighbouring bins of a full 360 degree circle,
  weighted by the magnitude; HOF has a ninth "zero" bin taking pixels whose flow is below ``min_flow`` with
  weight 1;
- the 2 x 2 spatial cells of the patch at the trajectory's point are read from the integral histogram, the
  frame's (cells x bins) vector is L2-normalised (Wang et al. 2011), and the frames of each of the 3 temporal
  cells (5 frames each) are averaged.

Dimensions: HOG 8 x 12 = 96, HOF 9 x 12 = 108, MBHx and MBHy 8 x 12 = 96 each (MBH = 192), and the trajectory
shape 2 L = 30. Gradients are the centred ``[-1, 0, 1]`` differences (``cv::Sobel`` with ksize 1).
"""

from __future__ import annotations

import numpy as np

__all__ = ["CHANNELS", "DIMS", "BINS", "channel_dims", "frame_histograms", "cell_sums", "normalise_frames",
           "temporal_pool", "trajectory_shape", "TOTAL_BINS"]

CHANNELS = ("traj", "hog", "hof", "mbh")                  # paper 002 Table 2 rows: traject., HOG, HOF, MBH
BINS = {"hog": 8, "hof": 9, "mbhx": 8, "mbhy": 8}          # orientation bins of each histogram
_ORDER = ("hog", "hof", "mbhx", "mbhy")                    # layout of the stacked integral histogram
_OFFSET = {k: sum(BINS[o] for o in _ORDER[:i]) for i, k in enumerate(_ORDER)}
TOTAL_BINS = sum(BINS.values())                            # 33
DIMS = {"traj": 30, "hog": 96, "hof": 108, "mbhx": 96, "mbhy": 96, "mbh": 192}   # at L=15, 2x2x3


def channel_dims(length: int, nxy: int = 2, nt: int = 3) -> dict[str, int]:
    """Descriptor dimension per channel for trajectories of ``length`` frames in an ``nxy x nxy x nt`` grid."""
    cells = nxy * nxy * nt
    return {"traj": 2 * length, "hog": BINS["hog"] * cells, "hof": BINS["hof"] * cells,
            "mbhx": BINS["mbhx"] * cells, "mbhy": BINS["mbhy"] * cells, "mbh": 2 * BINS["mbhx"] * cells}


def _gradient(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centred differences (cv::Sobel ksize 1, replicated border): (H, W) float32 dx, dy."""
    p = np.pad(img, 1, mode="edge")
    return p[1:-1, 2:] - p[1:-1, :-2], p[2:, 1:-1] - p[:-2, 1:-1]


def _orientation_planes(dx: np.ndarray, dy: np.ndarray, bins: int, zero_bin: bool, min_flow: float) -> np.ndarray:
    """Per-pixel magnitude-weighted histogram as planes (bins + zero_bin, H, W) float32, each pixel's magnitude
    split linearly between its two adjacent orientation bins (DenseTrack's BuildDescMat)."""
    import cv2

    mag, ang = cv2.cartToPolar(dx, dy)                                           # radians in [0, 2 pi)
    fbin = ang.ravel() * np.float32(bins / (2 * np.pi))                          # orientation in bin units
    b0 = np.floor(fbin)
    w1 = fbin - b0
    b0 = b0.astype(np.intp) % bins
    b1 = (b0 + 1) % bins
    mag = mag.ravel()
    m0, m1 = mag * (1.0 - w1), mag * w1
    hw = mag.size
    out = np.zeros((bins + int(zero_bin)) * hw, np.float32)
    idx = np.arange(hw)
    if zero_bin:
        still = mag <= min_flow
        m0[still] = 0.0
        m1[still] = 0.0
        out[bins * hw:] = still
    out[b0 * hw + idx] = m0                                                      # b0 != b1: no collisions
    out[b1 * hw + idx] = m1
    return out.reshape(bins + int(zero_bin), *dx.shape)


def frame_histograms(grey: np.ndarray, flow: np.ndarray, min_flow: float = 0.4) -> np.ndarray:
    """Integral histograms of HOG, HOF, MBHx, MBHy of one frame, the 33 bin planes stacked vertically:
    (33 H + 1, W + 1) float64, so that bin b's rectangle sums read rows ``b H + y`` (the rows of earlier planes
    cancel in the four-corner difference).

    grey: (H, W) float32 intensities of frame t; flow: (H, W, 2) float32 pixels/frame from t to t + 1.
    """
    import cv2

    gx, gy = _gradient(grey)
    fx, fy = np.ascontiguousarray(flow[..., 0]), np.ascontiguousarray(flow[..., 1])
    ux, uy = _gradient(fx)
    vx, vy = _gradient(fy)
    planes = np.concatenate([
        _orientation_planes(gx, gy, BINS["hog"], False, min_flow),
        _orientation_planes(fx, fy, BINS["hof"] - 1, True, min_flow),
        _orientation_planes(ux, uy, BINS["mbhx"], False, min_flow),
        _orientation_planes(vx, vy, BINS["mbhy"], False, min_flow),
    ], axis=0)                                                                   # (33, H, W)
    nb, h, w = planes.shape
    return cv2.integral(planes.reshape(nb * h, w), sdepth=cv2.CV_64F)


def _rects(points: np.ndarray, width: int, height: int, patch: int) -> tuple[np.ndarray, np.ndarray]:
    """Top-left corners (N, 2) int of ``patch x patch`` rectangles centred on ``points``, kept inside the image
    (DenseTrack's GetRect)."""
    x = np.clip(np.round(points[:, 0] - patch / 2).astype(np.intp), 0, max(width - patch, 0))
    y = np.clip(np.round(points[:, 1] - patch / 2).astype(np.intp), 0, max(height - patch, 0))
    return x, y


def cell_sums(integral: np.ndarray, points: np.ndarray, height: int, patch: int = 32, nxy: int = 2) -> np.ndarray:
    """Histogram of each of the ``nxy x nxy`` cells of the patch at each point: (N, nxy*nxy, 33).

    integral: from :func:`frame_histograms` for a frame ``height`` pixels high; points: (N, 2) x, y pixels at
    this scale. Cells are ordered x-major as in DenseTrack (x outer, y inner).
    """
    width = integral.shape[1] - 1
    nb = (integral.shape[0] - 1) // height
    size = min(patch, width, height)
    x0, y0 = _rects(points, width, height, size)
    step = size // nxy
    base = (np.arange(nb) * height)[None, :]                                     # (1, 33) row offset per bin
    out = np.empty((points.shape[0], nxy * nxy, nb), np.float64)
    k = 0
    for i in range(nxy):
        xa, xb = (x0 + i * step)[:, None], (x0 + (i + 1) * step)[:, None]
        for j in range(nxy):
            ya, yb = base + (y0 + j * step)[:, None], base + (y0 + (j + 1) * step)[:, None]
            out[:, k] = integral[yb, xb] - integral[ya, xb] - integral[yb, xa] + integral[ya, xa]
            k += 1
    return np.maximum(out, 0.0)


def normalise_frames(sums: np.ndarray) -> np.ndarray:
    """L2-normalise each frame's (cells x bins) vector per histogram type: (..., cells, 33) -> same shape."""
    out = np.empty_like(sums)
    for name in _ORDER:
        sl = slice(_OFFSET[name], _OFFSET[name] + BINS[name])
        block = sums[..., sl]
        norm = np.sqrt((block ** 2).sum(axis=(-2, -1), keepdims=True))
        out[..., sl] = block / np.maximum(norm, 1e-12)
    return out


def temporal_pool(frames: np.ndarray, nt: int = 3) -> dict[str, np.ndarray]:
    """Average the L per-frame cell histograms ``(N, L, cells, 33)`` over ``nt`` temporal cells; per channel
    ``(N, nt * cells * bins)`` float32 with the layout (time, cell, bin). MBH is MBHx then MBHy."""
    n, length = frames.shape[:2]
    edges = np.linspace(0, length, nt + 1).round().astype(int)
    pooled = np.stack([frames[:, a:b].mean(axis=1) for a, b in zip(edges[:-1], edges[1:])], axis=1)
    out = {}
    for name in _ORDER:
        sl = slice(_OFFSET[name], _OFFSET[name] + BINS[name])
        out[name] = pooled[..., sl].reshape(n, -1).astype(np.float32)
    out["mbh"] = np.concatenate([out.pop("mbhx"), out.pop("mbhy")], axis=1)
    return out


def trajectory_shape(points: np.ndarray) -> np.ndarray:
    """Wang et al.'s trajectory descriptor: displacements normalised by their summed magnitude.

    points: (N, L + 1, 2) pixels -> (N, 2 L) float32.
    """
    d = np.diff(points, axis=1)                              # (N, L, 2)
    total = np.linalg.norm(d, axis=2).sum(axis=1)            # (N,)
    return (d / np.maximum(total, 1e-12)[:, None, None]).reshape(len(points), -1).astype(np.float32)
