"""A pinhole camera in the OpenCV convention: camera x right, y down, z forward; pixels with the origin at the
top-left pixel's centre. The simulator renders through it and adapters attach it to episodes
(:attr:`bench.core.types.Episode.camera`), so a method can project 3D joints into the image.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from bench.core.errors import ConfigError

__all__ = ["Camera", "project"]


@dataclass(frozen=True, slots=True, eq=False)
class Camera:
    """Pinhole camera: ``x_cam = R @ x_world + t``; ``u = fx x/z + cx``, ``v = fy y/z + cy`` pixels."""

    fx: float
    fy: float
    cx: float
    cy: float
    R: np.ndarray          # (3, 3) world → camera rotation
    t: np.ndarray          # (3,) metres, translation world → camera
    width: int
    height: int

    @property
    def position(self) -> np.ndarray:
        """(3,) metres, camera centre in the world."""
        return -self.R.T @ self.t

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def look_at(cls, eye, target, *, size: tuple[int, int] = (320, 240), hfov_deg: float = 58.5) -> Camera:
        """A camera at ``eye`` looking at ``target`` (world Y up), square pixels, horizontal FOV in degrees.

        The default FOV is CAD-60's Kinect intrinsics (``fx = 320 / 1.122133`` at 320 px wide).
        """
        eye, target = np.asarray(eye, float), np.asarray(target, float)
        f = target - eye
        if np.linalg.norm(f) == 0:
            raise ConfigError("camera eye and target coincide")
        f = f / np.linalg.norm(f)
        right = np.cross(f, [0.0, 1.0, 0.0])
        if np.linalg.norm(right) < 1e-6:
            raise ConfigError("camera looks straight up or down; give a target off the vertical")
        right /= np.linalg.norm(right)
        down = np.cross(f, right)
        R = np.stack([right, down, f])
        w, h = size
        fx = (w / 2) / np.tan(np.radians(hfov_deg) / 2)
        return cls(fx, fx, (w - 1) / 2, (h - 1) / 2, R, -R @ eye, int(w), int(h))

    def as_dict(self) -> dict[str, object]:
        return {"K": self.K.tolist(), "R": self.R.tolist(), "t": self.t.tolist(), "size": [self.width, self.height]}


def project(camera: Camera, points: np.ndarray) -> np.ndarray:
    """``points (..., 3)`` world metres → ``(..., 3)`` u, v pixels and depth z metres (NaN u, v behind the camera)."""
    pc = np.asarray(points, float) @ camera.R.T + camera.t
    z = pc[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(z > 1e-6, camera.fx * pc[..., 0] / z + camera.cx, np.nan)
        v = np.where(z > 1e-6, camera.fy * pc[..., 1] / z + camera.cy, np.nan)
    return np.stack([u, v, z], axis=-1)
