"""Robustness copies of image episodes for the keypoints2d task: motion blur and occluding patches.

:class:`PerturbedFrames` wraps an episode's frame reader and perturbs each frame on read, seeded by (seed,
episode, frame, kind), so the copies cost no disk and are the same pixels in every process.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from bench.datasets.frames import iter_frames
from bench.core.errors import ConfigError
from bench.core.types import Episode

__all__ = ["PERTURBATIONS", "MotionBlur", "Occlusion", "PerturbedFrames", "motion_blur_kernel", "perturb_frame"]

PERTURBATIONS = ("blur", "occlusion")


@dataclass(frozen=True, slots=True)
class MotionBlur:
    """Directional motion blur: a normalised line kernel of seeded angle, convolved over the whole frame."""

    length_frac: float = 0.05    # kernel length / longer side of the median person box in the frame
    min_length: int = 3          # px; the kernel is at least this long (and odd)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.length_frac) and self.length_frac > 0):
            raise ConfigError(f"motion blur length_frac must be > 0, got {self.length_frac!r}")
        if self.min_length < 1:
            raise ConfigError(f"motion blur min_length must be >= 1 px, got {self.min_length!r}")


@dataclass(frozen=True, slots=True)
class Occlusion:
    """Solid patches of seeded colour over a seeded subset of each person's labelled joints."""

    joint_frac: float = 0.15     # fraction of a person's labelled joints covered (at least one)
    size_frac: float = 0.15      # patch side / longer side of the person's box
    jitter: float = 0.25         # patch centre offset from the joint, uniform in ± jitter x side

    def __post_init__(self) -> None:
        if not 0 < self.joint_frac <= 1:
            raise ConfigError(f"occlusion joint_frac must be in (0, 1], got {self.joint_frac!r}")
        if not (np.isfinite(self.size_frac) and self.size_frac > 0):
            raise ConfigError(f"occlusion size_frac must be > 0, got {self.size_frac!r}")
        if not 0 <= self.jitter <= 1:
            raise ConfigError(f"occlusion jitter must be in [0, 1], got {self.jitter!r}")

def _rng(seed: int, episode_id: str, t: int, kind: str) -> np.random.Generator:
    # crc32, not hash(): the same pixels in every process (hash() is salted per interpreter)
    return np.random.default_rng([seed & 0xFFFFFFFF, zlib.crc32(episode_id.encode()), t,
                                  PERTURBATIONS.index(kind)])


def _long_sides(boxes: np.ndarray) -> np.ndarray:
    """Longer side ``(P,)`` px of boxes ``(P, 4)`` xywh; NaN where a box is missing or empty."""
    s = np.max(boxes[:, 2:], axis=1) if boxes.size else np.zeros(0)
    return np.where(np.isfinite(s) & (s > 0), s, np.nan)


def motion_blur_kernel(length: int, angle_deg: float) -> np.ndarray:
    """``(L, L)`` float32 kernel summing to 1: a line of ``length`` px through the centre at ``angle_deg``."""
    c = (length - 1) / 2.0
    r = np.linspace(-c, c, 4 * length)
    a = np.deg2rad(angle_deg)
    xs = np.clip(np.rint(c + r * np.cos(a)).astype(int), 0, length - 1)
    ys = np.clip(np.rint(c + r * np.sin(a)).astype(int), 0, length - 1)
    k = np.zeros((length, length), np.float32)
    np.add.at(k, (ys, xs), 1.0)
    return k / k.sum()


def perturb_frame(img: np.ndarray, kind: str, boxes: np.ndarray, joints: np.ndarray, rng: np.random.Generator,
                  blur: MotionBlur = MotionBlur(), occlusion: Occlusion = Occlusion()) -> np.ndarray:
    """A perturbed copy of ``img (H, W, 3)`` uint8; ``boxes (P, 4)`` xywh and ``joints (P, J, 3)`` are the frame's
    GT persons (sizes and joint positions). The input is not modified."""
    out = np.array(img, dtype=np.uint8, copy=True)
    sides = _long_sides(np.asarray(boxes, dtype=np.float64).reshape(-1, 4))
    if kind == "blur":
        import cv2  # frames are decoded through OpenCV already

        scale = np.nanmedian(sides) if np.isfinite(sides).any() else float(min(out.shape[:2]))
        length = max(int(blur.min_length), round(float(blur.length_frac * scale)))
        length += 1 - length % 2                                              # odd: centred kernel
        kernel = motion_blur_kernel(length, float(rng.uniform(0.0, 180.0)))
        return cv2.filter2D(out, -1, kernel, borderType=cv2.BORDER_REFLECT)
    if kind != "occlusion":
        raise ConfigError(f"unknown perturbation {kind!r}; expected one of {PERTURBATIONS}")
    h, w = out.shape[:2]
    j = np.asarray(joints, dtype=np.float64).reshape(len(sides), -1, 3)
    for p in range(len(sides)):
        lab = np.flatnonzero((j[p, :, 2] > 0) & np.isfinite(j[p, :, :2]).all(-1))
        if not lab.size:
            continue
        side = sides[p]
        if not np.isfinite(side):
            ext = j[p, lab, :2].max(0) - j[p, lab, :2].min(0)
            side = float(ext.max())
        side = max(4.0, occlusion.size_frac * side)
        k = max(1, round(occlusion.joint_frac * lab.size))
        for q in rng.choice(lab, size=k, replace=False):
            cx, cy = j[p, q, :2] + rng.uniform(-occlusion.jitter, occlusion.jitter, 2) * side
            colour = rng.integers(0, 256, 3)
            x0, x1 = int(np.clip(round(cx - side / 2), 0, w)), int(np.clip(round(cx + side / 2), 0, w))
            y0, y1 = int(np.clip(round(cy - side / 2), 0, h)), int(np.clip(round(cy + side / 2), 0, h))
            out[y0:y1, x0:x1] = colour.astype(np.uint8)
    return out


class PerturbedFrames:
    """A lazy ``Episode.frames`` reader: the base reader's frames, each perturbed on decode (seeded per frame).

    Like :mod:`bench.datasets.frames` readers it is callable (``(T, H, W, 3)``), iterable and indexable.
    """

    __slots__ = ("base", "blur", "boxes", "episode_id", "joints", "kind", "n", "occlusion", "seed")

    def __init__(self, base: object, kind: str, episode: Episode, seed: int, blur: MotionBlur, occlusion: Occlusion):
        if kind not in PERTURBATIONS:
            raise ConfigError(f"unknown perturbation {kind!r}; expected one of {PERTURBATIONS}")
        self.base, self.kind, self.episode_id, self.seed = base, kind, episode.id, int(seed)
        self.blur, self.occlusion = blur, occlusion
        t_n = episode.num_frames
        self.boxes = (np.asarray(episode.boxes, dtype=np.float64) if episode.boxes is not None
                      else np.full((t_n, 0, 4), np.nan))                       # (T, P, 4)
        self.joints = np.asarray(episode.joints2d, dtype=np.float64)            # (T, P, J, 3)
        self.n = len(base) if hasattr(base, "__len__") else t_n                 # type: ignore[arg-type]

    def _apply(self, t: int, img: np.ndarray) -> np.ndarray:
        tt = min(t, self.joints.shape[0] - 1)
        return perturb_frame(img, self.kind, self.boxes[tt], self.joints[tt],
                             _rng(self.seed, self.episode_id, t, self.kind), self.blur, self.occlusion)

    def __len__(self) -> int:
        return self.n

    def __iter__(self) -> Iterator[np.ndarray]:
        for t, img in enumerate(iter_frames(self.base, f"episode {self.episode_id!r}")):
            yield self._apply(t, img)

    def __getitem__(self, t: int) -> np.ndarray:
        if hasattr(self.base, "__getitem__"):
            return self._apply(t, np.asarray(self.base[t]))                     # type: ignore[index]
        for k, img in enumerate(self):
            if k == t:
                return img
        raise IndexError(t)

    def __call__(self) -> np.ndarray:
        return np.stack(list(self)) if self.n else np.zeros((0, 0, 0, 3), np.uint8)

    def __repr__(self) -> str:
        return f"PerturbedFrames({self.kind}, {self.n} frames of {self.episode_id!r})"
