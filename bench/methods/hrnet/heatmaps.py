"""Top-down crops, Gaussian heatmap targets and sub-pixel (DARK) decoding, in numpy (no torch).

Coordinates: pixel centres at integer coordinates everywhere (OpenCV's ``warpAffine`` convention). A crop of
``W x H`` pixels maps the person box centre to ``((W - 1) / 2, (H - 1) / 2)``; a heatmap of stride ``s`` covers
the crop with pixel ``k`` centred on crop coordinate ``(k + 0.5) s - 0.5``, so the image → heatmap map is the
crop map with the scale divided by ``s`` and the centre moved to the heatmap's centre. Encoding places the
Gaussian at the exact (sub-pixel) heatmap coordinate and decoding inverts the same affine map, so the round
trip has no half-pixel bias (Huang et al., "The Devil is in the Details", CVPR 2020, unbiased encoding).

Decoding (Zhang et al., "Distribution-Aware Coordinate Representation for Human Pose Estimation", CVPR 2020):
argmax, then the heatmap is modulated by a Gaussian blur (kernel ``blur`` pixels, as DARK's 11 → σ = 2 at 64x48),
log-transformed and refined by one Newton step of its second-order Taylor expansion at the maximum,
``μ = m - H⁻¹ ∇``. ``dark=False`` gives HRNet's classic quarter-pixel shift towards the higher neighbour.

Shapes: ``N`` crops, ``J`` joints, heatmaps ``(N, J, h, w)``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["box_center_size", "crop_affine", "apply_affine", "invert_affine", "warp", "encode", "decode",
           "dark_refine", "dark_kernel"]


def box_center_size(box: np.ndarray, aspect: float, padding: float = 1.25) -> tuple[np.ndarray, np.ndarray]:
    """Centre ``(2,)`` and size ``(2,)`` (w, h) pixels of an ``x, y, w, h`` box grown to ``aspect = w / h``.

    As HRNet's ``_xywh2cs``: the short side is extended to the crop's aspect ratio, then both by ``padding``.
    """
    x, y, w, h = (float(v) for v in box)
    center = np.array([x + w * 0.5, y + h * 0.5])
    w, h = max(w, 1.0), max(h, 1.0)
    if w > aspect * h:
        h = w / aspect
    else:
        w = h * aspect
    return center, np.array([w * padding, h * padding])


def crop_affine(center: np.ndarray, size: np.ndarray, out_wh: tuple[int, int], rotation_deg: float = 0.0,
                stride: float = 1.0) -> np.ndarray:
    """``(2, 3)`` affine map from image pixels to a crop of ``out_wh = (W, H)`` pixels (or its heatmap at ``stride``).

    The region of ``size = (w, h)`` image pixels around ``center`` fills the crop; ``rotation_deg`` rotates the
    image content counter-clockwise in the crop (HRNet's augmentation).
    """
    W, H = out_wh
    s = W / float(size[0]) / stride                   # the aspect is matched, so x and y scale alike
    a = np.radians(rotation_deg)
    R = s * np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    dst_c = np.array([(W / stride - 1) * 0.5, (H / stride - 1) * 0.5])
    return np.hstack([R, (dst_c - R @ np.asarray(center, float))[:, None]])


def invert_affine(A: np.ndarray) -> np.ndarray:
    R, t = A[:, :2], A[:, 2]
    Ri = np.linalg.inv(R)
    return np.hstack([Ri, (-Ri @ t)[:, None]])


def apply_affine(A: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """``pts (..., 2)`` → ``(..., 2)``."""
    return pts @ A[:, :2].T + A[:, 2]


def warp(img: np.ndarray, A: np.ndarray, out_wh: tuple[int, int]) -> np.ndarray:
    """The crop ``(H, W, 3)`` of ``img`` under affine ``A`` (bilinear, black outside the image)."""
    import cv2

    return cv2.warpAffine(img, A, (int(out_wh[0]), int(out_wh[1])), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))


def encode(points: np.ndarray, visible: np.ndarray, hw: tuple[int, int], sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian heatmaps ``(N, J, h, w)`` float32 and target weights ``(N, J)`` float32.

    ``points (N, J, 2)`` heatmap coordinates (sub-pixel); ``visible (N, J)`` > 0 where the joint is labelled.
    A joint whose Gaussian lies entirely outside the map (3σ), or is not labelled or not finite, gets weight 0
    and an all-zero map (HRNet's ``generate_target``).
    """
    h, w = hw
    pts = np.asarray(points, float)
    N, J = pts.shape[:2]
    finite = np.isfinite(pts).all(axis=-1)
    p = np.where(finite[..., None], pts, -1e6)
    inside = ((p[..., 0] > -3 * sigma) & (p[..., 0] < w - 1 + 3 * sigma) &
              (p[..., 1] > -3 * sigma) & (p[..., 1] < h - 1 + 3 * sigma))
    weight = ((np.asarray(visible) > 0) & finite & inside).astype(np.float32)
    xs, ys = np.arange(w, dtype=float), np.arange(h, dtype=float)
    gx = np.exp(-((xs[None, None, :] - p[..., 0:1]) ** 2) / (2 * sigma ** 2))     # (N, J, w)
    gy = np.exp(-((ys[None, None, :] - p[..., 1:2]) ** 2) / (2 * sigma ** 2))     # (N, J, h)
    maps = (gy[..., :, None] * gx[..., None, :]).astype(np.float32) * weight[..., None, None]
    return maps, weight


def dark_kernel(sigma: float) -> int:
    """The odd blur kernel whose OpenCV σ matches the target σ (DARK: 11 for σ = 2 at 64x48)."""
    k = 2 * ((sigma - 0.8) / 0.3 + 1) + 1
    return max(3, int(2 * round((k - 1) / 2) + 1))


def _blur(maps: np.ndarray, kernel: int) -> np.ndarray:
    from scipy.ndimage import gaussian_filter

    sigma = 0.3 * ((kernel - 1) * 0.5 - 1) + 0.8        # OpenCV's sigma for a kernel of this size (DARK uses cv2)
    radius = (kernel - 1) // 2
    # zeros outside (not DARK's reflected border): a reflected peak pulls joints near the edge inwards
    out = gaussian_filter(maps, sigma=(0, 0, sigma, sigma), mode="constant", radius=(0, 0, radius, radius))
    # DARK rescales each blurred map to its original maximum
    peak_before = maps.max(axis=(2, 3), keepdims=True)
    peak_after = np.maximum(out.max(axis=(2, 3), keepdims=True), 1e-12)
    return out * peak_before / peak_after


def dark_refine(maps: np.ndarray, coords: np.ndarray, blur: int = 11) -> np.ndarray:
    """DARK's Taylor refinement of integer argmax ``coords (N, J, 2)`` on ``maps (N, J, h, w)``."""
    N, J, h, w = maps.shape
    m = _blur(maps.astype(np.float64), blur) if blur > 1 else maps.astype(np.float64)
    lm = np.log(np.maximum(m, 1e-10))
    out = coords.astype(float).copy()
    x = coords[..., 0].astype(int)
    y = coords[..., 1].astype(int)
    ok = (x >= 1) & (x < w - 1) & (y >= 1) & (y < h - 1)
    n_idx, j_idx = np.nonzero(ok)
    if not len(n_idx):
        return out
    xx, yy = x[n_idx, j_idx], y[n_idx, j_idx]
    L = lm[n_idx, j_idx]

    def at(dy: int, dx: int) -> np.ndarray:
        return L[np.arange(len(xx)), yy + dy, xx + dx]

    c = at(0, 0)
    dx = 0.5 * (at(0, 1) - at(0, -1))
    dy = 0.5 * (at(1, 0) - at(-1, 0))
    dxx = at(0, 1) - 2 * c + at(0, -1)
    dyy = at(1, 0) - 2 * c + at(-1, 0)
    dxy = 0.25 * (at(1, 1) - at(1, -1) - at(-1, 1) + at(-1, -1))
    det = dxx * dyy - dxy ** 2
    good = np.abs(det) > 1e-12
    inv_det = np.where(good, 1.0 / np.where(good, det, 1.0), 0.0)
    ox = -(dyy * dx - dxy * dy) * inv_det
    oy = -(-dxy * dx + dxx * dy) * inv_det
    # a Newton step that leaves the argmax's pixel neighbourhood comes from a flat or noisy map: keep the argmax
    keep = good & (np.abs(ox) <= 1) & (np.abs(oy) <= 1)
    out[n_idx, j_idx, 0] += np.where(keep, ox, 0.0)
    out[n_idx, j_idx, 1] += np.where(keep, oy, 0.0)
    return out


def decode(maps: np.ndarray, *, dark: bool = True, blur: int = 11) -> tuple[np.ndarray, np.ndarray]:
    """Heatmap coordinates ``(N, J, 2)`` (x, y, sub-pixel) and peak values ``(N, J)`` of ``maps (N, J, h, w)``."""
    maps = np.asarray(maps, dtype=np.float32)
    N, J, h, w = maps.shape
    flat = maps.reshape(N, J, -1)
    idx = flat.argmax(axis=-1)
    maxval = flat.max(axis=-1)
    coords = np.stack([idx % w, idx // w], axis=-1).astype(float)          # (N, J, 2)
    if dark:
        coords = dark_refine(maps, coords, blur)
    else:                                                                  # HRNet: 0.25 px towards the higher side
        x, y = coords[..., 0].astype(int), coords[..., 1].astype(int)
        n, j = np.meshgrid(np.arange(N), np.arange(J), indexing="ij")
        inx = (x > 0) & (x < w - 1)
        iny = (y > 0) & (y < h - 1)
        xr, xl = np.clip(x + 1, 0, w - 1), np.clip(x - 1, 0, w - 1)
        yd, yu = np.clip(y + 1, 0, h - 1), np.clip(y - 1, 0, h - 1)
        coords[..., 0] += np.where(inx, 0.25 * np.sign(maps[n, j, y, xr] - maps[n, j, y, xl]), 0.0)
        coords[..., 1] += np.where(iny, 0.25 * np.sign(maps[n, j, yd, x] - maps[n, j, yu, x]), 0.0)
    return coords, maxval
