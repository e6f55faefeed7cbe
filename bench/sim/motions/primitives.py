"""Building blocks of every motion: phase curves, the :class:`Pose` a primitive writes, and the movements
several datasets share (hand to the face, an overarm throw, gait, sitting down, standing still, talking hands).

A primitive writes joint angles and root motion for one take onto a :class:`Pose` as a function of phase
``u (T,)`` in [0, 1]. Angles are anatomical degrees, for the performer's dominant ("main", right) side;
left-handed performers are mirrored afterwards. ``arm(elev, az)``: elevation from hanging (0) through forward
horizontal (90, az 0) to overhead (180); az is the plane of elevation, 0 forward, 90 sideways out. ``leg``
likewise (elev = hip flexion), ``knee``/``elbow`` flexion, ``spine(flex forward, bend to the right, twist to the
left)``, ``neck(flex down, turn left, tilt right)``. Root offsets are metres in the performer's initial facing
frame (x left, y up, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from bench.sim.body import FOOT_CONTACTS, SIM_JOINTS

__all__ = ["JOINT", "Pose", "Builder", "MotionSpec", "ramp", "hold", "keys", "progress", "cyc",
           "EAR", "MOUTH", "EYE", "OFF_FACE", "REST_ARM", "toward", "hand_to_head", "overarm", "gait",
           "sit_motion", "still", "talk_hands"]

JOINT = {n: i for i, n in enumerate(SIM_JOINTS)}     # sim joint name → index
_SIDE = {"main": "right", "off": "left", "R": "right", "L": "left"}


def ramp(u: np.ndarray, a: float, b: float) -> np.ndarray:
    """Smooth step 0 → 1 between phases a and b."""
    t = np.clip((u - a) / max(b - a, 1e-9), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def hold(u: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    """0 → 1 over [a, b], 1 until c, → 0 over [c, d]."""
    return ramp(u, a, b) * (1 - ramp(u, c, d))


def keys(u: np.ndarray, *pts: tuple[float, float]) -> np.ndarray:
    """Cosine-eased interpolation through keyframes ``(phase, value)``; constant outside."""
    x = np.array([p[0] for p in pts])
    y = np.array([p[1] for p in pts], dtype=float)
    i = np.clip(np.searchsorted(x, u, side="right") - 1, 0, len(x) - 2)
    t = np.clip((u - x[i]) / np.maximum(x[i + 1] - x[i], 1e-9), 0.0, 1.0)
    return y[i] + (y[i + 1] - y[i]) * (0.5 - 0.5 * np.cos(np.pi * t))


def progress(u: np.ndarray, a: float, b: float, edge: float = 0.25) -> np.ndarray:
    """0 → 1 over [a, b] at constant rate, easing in and out over ``edge`` of the span (a turn, a spin)."""
    x = np.linspace(0.0, 1.0, 257)
    rate = hold(x, 0.0, edge, 1 - edge, 1.0)
    cum = np.concatenate([[0.0], np.cumsum((rate[1:] + rate[:-1]) / 2)])
    return np.interp((u - a) / (b - a), x, cum / cum[-1])


def cyc(u: np.ndarray, n: float, phase: float = 0.0) -> np.ndarray:
    return np.sin(2 * np.pi * n * u + phase)


class Pose:
    """Mutable per-take buffers in degrees and metres; primitives overwrite the parts they move."""

    def __init__(self, u: np.ndarray, stature: float):
        T = len(u)
        self.u, self.H = u, stature
        self.ang = np.zeros((T, len(SIM_JOINTS), 3))      # degrees, Euler components as in body.EULER
        self.off = np.zeros((T, 3))                         # metres, root offset (x left, y lift, z forward)
        self.rot = np.zeros((T, 3))                         # degrees, root (yaw left, pitch forward, roll)
        self.contacts: tuple[int, ...] = FOOT_CONTACTS      # points that may touch the floor
        self._auto_ankle = {"left": True, "right": True}
        for s in ("L", "R"):
            self.arm(s, 6.0, 90.0, 0.0, 8.0)

    def _set(self, joint: str, a0, a1, a2) -> None:
        T = len(self.u)
        self.ang[:, JOINT[joint]] = np.stack([np.broadcast_to(np.asarray(a, float), (T,)) for a in (a0, a1, a2)], -1)

    def arm(self, side: str, elev=0.0, az=0.0, twist=0.0, elbow=0.0, wrist=0.0) -> None:
        s = _SIDE[side]
        sg = 1.0 if s == "left" else -1.0                   # the right side is the left mirrored (y, z negated)
        self._set(f"{s}_shoulder", sg * np.asarray(az), -np.asarray(elev), sg * np.asarray(twist))
        self._set(f"{s}_elbow", 0.0, -np.asarray(elbow), 0.0)
        self._set(f"{s}_wrist", 0.0, -np.asarray(wrist), 0.0)

    def leg(self, side: str, elev=0.0, az=0.0, twist=0.0, knee=0.0, ankle=None) -> None:
        s = _SIDE[side]
        sg = 1.0 if s == "left" else -1.0
        self._set(f"{s}_hip", sg * np.asarray(az), -np.asarray(elev), sg * np.asarray(twist))
        self._set(f"{s}_knee", 0.0, np.asarray(knee), 0.0)
        self._auto_ankle[s] = ankle is None
        self._set(f"{s}_ankle", 0.0, 0.0 if ankle is None else -np.asarray(ankle), 0.0)

    def legs(self, elev=0.0, knee=0.0) -> None:
        self.leg("L", elev, knee=knee)
        self.leg("R", elev, knee=knee)

    def spine(self, flex=0.0, bend=0.0, twist=0.0) -> None:
        for j in ("spine", "chest"):
            self._set(j, np.asarray(bend) / 2, np.asarray(flex) / 2, np.asarray(twist) / 2)

    def neck(self, flex=0.0, turn=0.0, tilt=0.0) -> None:
        for j in ("upper_neck", "head"):
            self._set(j, np.asarray(tilt) / 2, np.asarray(flex) / 2, np.asarray(turn) / 2)

    def hinge(self, pitch) -> None:
        """Lean the whole trunk forward at the hips by ``pitch`` degrees, thighs staying where they were."""
        self.rot[:, 1] += pitch
        for s in ("left", "right"):
            self.ang[:, JOINT[f"{s}_hip"], 1] -= pitch

    def seat(self) -> None:
        """Sitting on a chair: thighs horizontal, shanks vertical."""
        self.legs(90.0, 90.0)

    def finish_ankles(self) -> None:
        """Feet flat where the primitive did not set the ankle: cancel the shank's pitch in the world."""
        for s in ("left", "right"):
            if self._auto_ankle[s]:
                thigh = -self.ang[:, JOINT[f"{s}_hip"], 1] - self.rot[:, 1]
                shank = thigh - self.ang[:, JOINT[f"{s}_knee"], 1]
                self.ang[:, JOINT[f"{s}_ankle"], 1] = shank     # -(dorsiflexion), dorsiflexion = -shank


Builder = Callable[[Pose, np.ndarray, np.random.Generator], None]


@dataclass(frozen=True, slots=True)
class MotionSpec:
    name: str
    build: Builder
    duration: float          # seconds of one take at speed 1 and normal tempo
    rhythmic: bool = False   # dance/rhythm moves: tempo scales them (slow 1.5x, fast 0.67x longer)


# ---------------------------------------------------------------- hand to the face


# Arm poses (elev, az, twist, elbow) that put the palm at a face point of a 1.75 m body (solved numerically
# once, elbow kept lateral): the ear for a phone, the mouth for a cup or a toothbrush, the eye for a lens.
EAR, MOUTH, EYE, OFF_FACE = (87, -7, -24, 143), (45, -12, -32, 132), (77, -9, -33, 122), (39, -14, -24, 128)
REST_ARM = (6, 90, 0, 8)


def toward(p: Pose, side: str, w, target, rest=REST_ARM, wiggle=(0, 0, 0, 0)) -> None:
    """Arm at ``rest + w (target - rest) + wiggle`` (each a (elev, az, twist, elbow) tuple)."""
    p.arm(side, *(r + w * (t - r) + g for r, t, g in zip(rest, target, wiggle)))


def hand_to_head(p, u, rng, *, target, hold_span, neck=(0, 0, 0)):
    w = hold(u, *hold_span)
    toward(p, "main", w, target)
    p.neck(w * neck[0], w * neck[1], w * neck[2])


# ---------------------------------------------------------------- whole-body movements


def overarm(p, u, rng, scale=1.0, step=0.0):
    e = keys(u, (0.1, 6), (0.35, 150), (0.45, 165), (0.65, 50), (0.8, 25), (0.95, 6))
    el = keys(u, (0.1, 8), (0.35, 100), (0.45, 115), (0.65, 10), (0.95, 8))
    p.arm("main", e, keys(u, (0.1, 90), (0.35, 70), (0.65, 5), (0.95, 90)), 0, el)
    p.arm("off", keys(u, (0.1, 6), (0.4, 70), (0.65, 20), (0.95, 6)), 30, 0, 30)
    p.spine(scale * keys(u, (0.3, 0), (0.45, -10), (0.65, 25), (0.95, 0)),
            0, scale * keys(u, (0.2, 0), (0.45, -25), (0.65, 25), (0.95, 0)))
    if step:
        st = hold(u, 0.3, 0.5, 0.75, 0.95)
        p.leg("off", st * step, knee=st * step * 0.8)


def gait(p: Pose, u, n, *, stride=0.82, start=0.0, end=1.0, direction=1.0):
    """Walking for phases in [start, end] with ``n`` gait cycles; stride in fractions of stature."""
    g = np.clip((u - start) / (end - start), 0, 1)
    on = hold(u, start, start + 0.05, end - 0.05, end)
    ph = 2 * np.pi * n * g
    for s, off in (("L", 0.0), ("R", np.pi)):
        p.leg(s, on * (5 + 22 * np.sin(ph + off)), knee=on * (5 + 55 * np.maximum(0, np.cos(ph + off)) ** 2))
        p.arm(s, 6 + on * 18 * np.sin(ph + off + np.pi), 90 - on * 80, 0, 8 + on * 15)
    p.spine(on * 3, 0, on * 5 * np.sin(ph))
    p.off[:, 2] += direction * stride * p.H * n * g


def sit_motion(p, u, *, down=True):
    v = u if down else 1 - u
    th = keys(v, (0.2, 0), (0.7, 90))
    p.legs(th, keys(v, (0.2, 0), (0.7, 92)))
    p.hinge(keys(v, (0.2, 0), (0.45, 35), (0.75, 8), (0.9, 0)))
    reach = hold(v, 0.2, 0.4, 0.55, 0.75)
    for s in ("main", "off"):
        p.arm(s, 6 + 40 * reach, 90 - 70 * reach, 0, 8 + 20 * reach)


def still(p, u, rng):
    p.spine(0, 2 * cyc(u, 0.5, rng.uniform(0, 6)), 0)
    p.neck(3 * cyc(u, 0.7, rng.uniform(0, 6)), 8 * cyc(u, 0.4, rng.uniform(0, 6)))


def talk_hands(p, u, rng, amp=1.0):
    for s in ("main", "off"):
        ph = rng.uniform(0, 6, 3)
        p.arm(s, 20 + amp * (12 + 10 * cyc(u, 2.3, ph[0])), 40 + 20 * cyc(u, 1.1, ph[1]), 0,
              70 + amp * 25 * cyc(u, 3.1, ph[2]))
    p.neck(6 * cyc(u, 2.0, 1.0), 15 * cyc(u, 0.6, 2.0))
