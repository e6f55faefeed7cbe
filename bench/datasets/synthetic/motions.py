"""Motion primitives for every class the papers name, as parametric functions of normalised phase.

Each primitive writes joint angles and root motion for one take onto a :class:`Pose` as a function of phase
``u (T,)`` in [0, 1]; :func:`generate` adds the variation a real performer brings (speed, amplitude about the
rest pose, handedness by mirroring, a random time warp, idle lead-in and lead-out, posture offsets, slow drift,
random cycle counts) and, for elderly subjects, a stoop and a tremor. Several pairs are deliberately close, as in
the real data: high arm wave / two hand wave, drink / phone call, sit down / stand up (time-reversed), help /
perform task (the same sweep at two heights, paper 002), hello / call and coming / going (paper 003).

Angles in a primitive are anatomical degrees, for the performer's dominant ("main", right) side; left-handed
performers are mirrored afterwards. ``arm(elev, az)``: elevation from hanging (0) through forward horizontal
(90, az 0) to overhead (180); az is the plane of elevation, 0 forward, 90 sideways out. ``leg`` likewise
(elev = hip flexion), ``knee``/``elbow`` flexion, ``spine(flex forward, bend to the right, twist to the left)``,
``neck(flex down, turn left, tilt right)``. Root offsets are metres in the performer's initial facing frame
(x left, y up, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from bench.datasets.synthetic.body import (
    EULER,
    FOOT_CONTACTS,
    HAND_CONTACTS,
    SIM,
    SIM_JOINTS,
    forward_kinematics,
)
from bench.datasets.synthetic.subjects import SubjectProfile

__all__ = ["CLASSES", "MOTIONS", "DLSAM_CATEGORY", "MotionSpec", "Motion", "Pose", "generate"]

_I = {n: i for i, n in enumerate(SIM_JOINTS)}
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
        self.ang[:, _I[joint]] = np.stack([np.broadcast_to(np.asarray(a, float), (T,)) for a in (a0, a1, a2)], -1)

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
            self.ang[:, _I[f"{s}_hip"], 1] -= pitch

    def seat(self) -> None:
        """Sitting on a chair: thighs horizontal, shanks vertical."""
        self.legs(90.0, 90.0)

    def finish_ankles(self) -> None:
        """Feet flat where the primitive did not set the ankle: cancel the shank's pitch in the world."""
        for s in ("left", "right"):
            if self._auto_ankle[s]:
                thigh = -self.ang[:, _I[f"{s}_hip"], 1] - self.rot[:, 1]
                shank = thigh - self.ang[:, _I[f"{s}_knee"], 1]
                self.ang[:, _I[f"{s}_ankle"], 1] = shank     # -(dorsiflexion), dorsiflexion = -shank


Builder = Callable[[Pose, np.ndarray, np.random.Generator], None]


@dataclass(frozen=True, slots=True)
class MotionSpec:
    name: str
    build: Builder
    duration: float          # seconds of one take at speed 1 and normal tempo
    rhythmic: bool = False   # dance/rhythm moves: tempo scales them (slow 1.5x, fast 0.67x longer)


@dataclass(frozen=True, slots=True, eq=False)
class Motion:
    """One generated take, ready for forward kinematics."""

    angles: np.ndarray       # (T, J, 3) radians, sim skeleton, body.EULER conventions
    root_pos: np.ndarray     # (T, 3) metres, world, pelvis
    root_rot: np.ndarray     # (T, 3) radians, (yaw, pitch, roll)
    joints: np.ndarray       # (T, J, 3) metres, world positions of the sim joints


# ---------------------------------------------------------------- primitives: arms


def _wave_high(p: Pose, u, rng, sides=("main",)) -> None:
    n, w = rng.integers(3, 6), hold(u, 0.08, 0.25, 0.8, 0.95)
    for k, s in enumerate(sides):
        ph = 2 * np.pi * n * u + 0.4 * k
        p.arm(s, 6 + w * (144 + 14 * np.sin(ph)), 90 - w * 20, 0, 8 + w * (22 + 14 * np.sin(ph + 1.2)))


def _two_hand_wave(p, u, rng):
    _wave_high(p, u, rng, ("main", "off"))


def _wave_horizontal(p, u, rng):
    n, w = rng.integers(2, 5), hold(u, 0.08, 0.25, 0.8, 0.95)
    p.arm("main", 6 + w * 84, 90 - w * (50 + 38 * cyc(u, n)), 0, 8 + w * 4)


def _hello(p, u, rng):
    n, w = rng.integers(3, 6), hold(u, 0.1, 0.3, 0.75, 0.92)
    p.arm("main", 6 + w * 84, 90 - w * 20, w * (20 * cyc(u, n)), 8 + w * 92)


def _call(p, u, rng):  # beckoning: palm up, forearm curls toward the body
    n, w = rng.integers(2, 5), hold(u, 0.1, 0.3, 0.75, 0.92)
    p.arm("main", 6 + w * 64, 90 - w * 75, 0, 8 + w * (55 + 35 * cyc(u, n)))


def _stop(p, u, rng):
    w = hold(u, 0.15, 0.35, 0.7, 0.9)
    p.arm("main", 6 + w * 80, 90 - w * 85, -w * 60, 8 + w * (10 + 4 * cyc(u, 1.5)), -w * 60)


def _pointing(p, u, rng):
    w, az = hold(u, 0.15, 0.35, 0.7, 0.9), rng.uniform(-10, 60)
    p.arm("main", 6 + w * 84, 90 + w * (az - 90), 0, 8 * (1 - w))
    p.neck(0, -w * az / 3)


# Arm poses (elev, az, twist, elbow) that put the palm at a face point of a 1.75 m body (solved numerically
# once, elbow kept lateral): the ear for a phone, the mouth for a cup or a toothbrush, the eye for a lens.
_EAR, _MOUTH, _EYE, _OFF_FACE = (87, -7, -24, 143), (45, -12, -32, 132), (77, -9, -33, 122), (39, -14, -24, 128)
_REST_ARM = (6, 90, 0, 8)


def _toward(p: Pose, side: str, w, target, rest=_REST_ARM, wiggle=(0, 0, 0, 0)) -> None:
    """Arm at ``rest + w (target - rest) + wiggle`` (each a (elev, az, twist, elbow) tuple)."""
    p.arm(side, *(r + w * (t - r) + g for r, t, g in zip(rest, target, wiggle)))


def _hand_to_head(p, u, rng, *, target, hold_span, neck=(0, 0, 0)):
    w = hold(u, *hold_span)
    _toward(p, "main", w, target)
    p.neck(w * neck[0], w * neck[1], w * neck[2])


def _phone(p, u, rng):
    _hand_to_head(p, u, rng, target=_EAR, hold_span=(0.05, 0.25, 0.8, 0.95), neck=(5, 0, 10))


def _drink(p, u, rng):
    _hand_to_head(p, u, rng, target=_MOUTH, hold_span=(0.1, 0.35, 0.6, 0.85), neck=(-22, 0, 0))


def _catch_cap(p, u, rng):
    up = keys(u, (0.15, 0), (0.35, 1), (0.45, 1), (0.65, 0.3), (0.85, 0.3), (0.95, 0))
    p.arm("main", 6 + up * 140, 90 - up * 60, 0, 8 + up * 20 + hold(u, 0.45, 0.6, 0.85, 0.95) * 80)
    p.neck(-25 * hold(u, 0.15, 0.35, 0.45, 0.6))
    p.spine(-8 * hold(u, 0.15, 0.35, 0.45, 0.6))


def _overarm(p, u, rng, scale=1.0, step=0.0):
    e = keys(u, (0.1, 6), (0.35, 150), (0.45, 165), (0.65, 50), (0.8, 25), (0.95, 6))
    el = keys(u, (0.1, 8), (0.35, 100), (0.45, 115), (0.65, 10), (0.95, 8))
    p.arm("main", e, keys(u, (0.1, 90), (0.35, 70), (0.65, 5), (0.95, 90)), 0, el)
    p.arm("off", keys(u, (0.1, 6), (0.4, 70), (0.65, 20), (0.95, 6)), 30, 0, 30)
    p.spine(scale * keys(u, (0.3, 0), (0.45, -10), (0.65, 25), (0.95, 0)),
            0, scale * keys(u, (0.2, 0), (0.45, -25), (0.65, 25), (0.95, 0)))
    if step:
        st = hold(u, 0.3, 0.5, 0.75, 0.95)
        p.leg("off", st * step, knee=st * step * 0.8)


def _high_throw(p, u, rng):
    _overarm(p, u, rng)


def _throwing(p, u, rng):
    _overarm(p, u, rng, 1.3, 25.0)


def _toss_paper(p, u, rng):
    e = keys(u, (0.15, 6), (0.4, -25), (0.6, 70), (0.75, 50), (0.95, 6))
    p.arm("main", e, 80 - 70 * hold(u, 0.15, 0.4, 0.75, 0.95), 0, keys(u, (0.15, 8), (0.4, 35), (0.6, 15), (0.95, 8)))
    p.spine(10 * hold(u, 0.4, 0.6, 0.7, 0.95))


def _draw(p, u, rng, strokes):
    """Trace a figure with the hand in front: ``strokes`` = [(phase, elev, az)] keyframes."""
    w = hold(u, 0.0, 0.2, 0.85, 1.0)
    e = keys(u, *[(k, v) for k, v, _ in strokes])
    a = keys(u, *[(k, v) for k, _, v in strokes])
    p.arm("main", 6 + w * (e - 6), 90 + w * (a - 90), 0, 8 + w * 17)


def _draw_x(p, u, rng):
    _draw(p, u, rng, [(0.2, 115, -5), (0.4, 65, 45), (0.48, 115, 45), (0.72, 65, -5), (0.85, 90, 20)])


def _draw_tick(p, u, rng):
    _draw(p, u, rng, [(0.2, 95, -10), (0.38, 70, 5), (0.65, 125, 45), (0.85, 90, 20)])


def _clap(p, u, rng):
    n, w = rng.integers(3, 7), hold(u, 0.08, 0.22, 0.82, 0.95)
    closed = 0.5 + 0.5 * cyc(u, n)
    for s in ("main", "off"):
        _toward(p, s, w, (36, 40 - 55 * closed, -18, 91))   # closed: palms meet in front of the chest


def _umbrella(p, u, rng):
    down, up = hold(u, 0.05, 0.3, 0.35, 0.5), hold(u, 0.42, 0.65, 0.8, 1.0)
    p.spine(40 * down)
    p.legs(0, 15 * down)
    p.arm("main", 6 + 45 * down + 110 * up, 90 - 75 * down - 60 * up, 0, 8 + 70 * up)
    p.neck(-15 * up)


def _bend(p, u, rng):
    b = hold(u, 0.15, 0.45, 0.6, 0.9)
    p.legs(0, 12 * b)
    p.hinge(45 * b)
    p.spine(25 * b)
    for s in ("main", "off"):
        p.arm(s, 6 + 55 * b, 90 - 80 * b, 0, 8 + 20 * b)


# ---------------------------------------------------------------- primitives: legs and locomotion


def _kick(p, u, rng, side_kick=False):
    k = keys(u, (0.15, 0), (0.35, 0.4), (0.5, 1), (0.65, 0.35), (0.85, 0))
    if side_kick:
        p.leg("main", 55 * k, 90, 0, 15 * k, ankle=0)
        p.spine(0, -15 * k)
        p.arm("off", 6 + 40 * k, 90)
    else:
        knee = keys(u, (0.15, 0), (0.35, 70), (0.5, 5), (0.65, 55), (0.85, 0))
        p.leg("main", 75 * k, 0, 0, knee, ankle=-25 * k)
        p.spine(-8 * k)
        p.arm("off", 6 + 30 * k, 20)


def _forward_kick(p, u, rng):
    _kick(p, u, rng)


def _side_kick(p, u, rng):
    _kick(p, u, rng, True)


def _gait(p: Pose, u, n, *, stride=0.82, start=0.0, end=1.0, direction=1.0):
    """Walking for phases in [start, end] with ``n`` gait cycles; stride in fractions of stature."""
    g = np.clip((u - start) / (end - start), 0, 1)
    on = hold(u, start, start + 0.05, end - 0.05, end)
    ph = 2 * np.pi * n * g
    for s, off in (("L", 0.0), ("R", np.pi)):
        p.leg(s, on * (5 + 22 * np.sin(ph + off)), knee=on * (5 + 55 * np.maximum(0, np.cos(ph + off)) ** 2))
        p.arm(s, 6 + on * 18 * np.sin(ph + off + np.pi), 90 - on * 80, 0, 8 + on * 15)
    p.spine(on * 3, 0, on * 5 * np.sin(ph))
    p.off[:, 2] += direction * stride * p.H * n * g


def _walk(p, u, rng):
    _gait(p, u, 3)


def _coming(p, u, rng):
    _gait(p, u, 2)
    p.off[:, 2] -= 0.82 * p.H * 2   # ends on the nominal spot, in front of the sensor


def _going(p, u, rng):
    p.rot[:, 0] += 180 * ramp(u, 0.05, 0.35)                    # turn round on the spot ...
    _gait(p, u, 2.5, start=0.35, direction=-1.0)                # ... then walk away (forward is -z of the start)
    st = hold(u, 0.05, 0.1, 0.3, 0.35) * np.maximum(0, np.sin(2 * np.pi * 3 * u))
    p.ang[:, _I["left_hip"], 1] -= 25 * st                      # small steps while turning
    p.ang[:, _I["left_knee"], 1] += 40 * st


def _walking(p, u, rng):  # D-LSAM: 10 s walking around a circle
    _gait(p, u, 8, stride=0.0)
    yaw = 360 * u * rng.choice([-1, 1])
    p.rot[:, 0] += yaw
    r, th = 1.3, np.radians(yaw)
    p.off[:, 0] += r * (1 - np.cos(th)) * np.sign(yaw[-1])
    p.off[:, 2] += r * np.sin(np.abs(th))


def _sit_motion(p, u, *, down=True):
    v = u if down else 1 - u
    th = keys(v, (0.2, 0), (0.7, 90))
    p.legs(th, keys(v, (0.2, 0), (0.7, 92)))
    p.hinge(keys(v, (0.2, 0), (0.45, 35), (0.75, 8), (0.9, 0)))
    reach = hold(v, 0.2, 0.4, 0.55, 0.75)
    for s in ("main", "off"):
        p.arm(s, 6 + 40 * reach, 90 - 70 * reach, 0, 8 + 20 * reach)


def _sit_down(p, u, rng):
    _sit_motion(p, u, down=True)


def _stand_up(p, u, rng):
    _sit_motion(p, u, down=False)


def _sitting(p, u, rng):  # D-LSAM "sitting": sit, stay, stand
    _sit_motion(p, np.clip(u / 0.4, 0, 1), down=True)
    late = u > 0.6
    v = np.clip((u - 0.6) / 0.4, 0, 1)
    q = Pose(v, p.H)
    _sit_motion(q, v, down=False)
    p.ang[late], p.rot[late] = q.ang[late], q.rot[late]


def _squat(p, u, rng):
    n = 3
    d = 0.5 - 0.5 * np.cos(2 * np.pi * n * u)
    p.legs(100 * d, 120 * d)
    p.hinge(35 * d)
    for s in ("main", "off"):
        p.arm(s, 6 + 84 * d, 90 - 90 * d, 0, 8)


def _jump(p, u, rng):
    crouch = keys(u, (0.1, 0), (0.3, 1), (0.38, 0), (0.58, 0), (0.66, 0.7), (0.85, 0))
    p.legs(50 * crouch, 80 * crouch)
    p.hinge(25 * crouch)
    fl = np.clip((u - 0.38) / 0.2, 0, 1)
    p.off[:, 1] += 0.14 * p.H * np.sin(np.pi * fl)
    e = keys(u, (0.1, 6), (0.3, -20), (0.5, 140), (0.62, 120), (0.85, 6))
    for s in ("main", "off"):
        p.arm(s, e, 90 - 70 * hold(u, 0.1, 0.3, 0.6, 0.85), 0, 15)


def _spin(p, u, rng):
    p.rot[:, 0] += 360 * progress(u, 0.2, 0.8)
    w = hold(u, 0.1, 0.25, 0.75, 0.9)
    p.leg("main", 45 * w, 45 * w, 0, 90 * w, ankle=-20 * w)
    for s in ("main", "off"):
        p.arm(s, 6 + 75 * w, 90 - 20 * w, 0, 8 + 25 * w)


def _thomas(p, u, rng):
    """Thomas flair: hands on the floor, straddled legs circling as the body turns (two rotations)."""
    w = hold(u, 0.05, 0.2, 0.85, 0.97)
    p.contacts = FOOT_CONTACTS + HAND_CONTACTS
    ph = 2 * np.pi * 2 * progress(u, 0.15, 0.9)
    p.rot[:, 0] += np.degrees(ph)
    p.hinge(70 * w)
    for s, o in (("L", 0.0), ("R", np.pi)):
        p.leg(s, p.rot[:, 1] + w * (60 + 25 * np.cos(ph + o)), w * (55 + 25 * np.sin(ph + o)), 0, 5 * w, ankle=-30 * w)
        p.arm(s, 6 + 72 * w, 90 - 60 * w, 0, 8)
    p.off[:, 1] += 0.03 * p.H * w * (1 + np.sin(2 * ph))


def _up_down(p, u, rng):
    n = 4
    b = 0.5 - 0.5 * np.cos(2 * np.pi * n * u)
    p.legs(28 * b, 45 * b)
    p.hinge(12 * b)
    for s, o in (("main", 0), ("off", np.pi)):
        p.arm(s, 15 + 15 * np.sin(2 * np.pi * n * u + o), 40, 0, 60 + 20 * b)
    p.neck(8 * b)


def _box_step(p, u, rng):
    n = 2
    q = (n * 4 * u) % 4          # four steps per box
    lift = np.sin(np.pi * (q % 1)) ** 2
    left = (np.floor(q) % 2) == 0
    p.leg("L", np.where(left, 25 * lift, 0) + 8 * np.cos(np.pi * q / 2), knee=np.where(left, 40 * lift, 5))
    p.leg("R", np.where(~left, 25 * lift, 0) - 8 * np.cos(np.pi * q / 2), knee=np.where(~left, 40 * lift, 5))
    p.off[:, 2] += 0.12 * p.H * np.sin(np.pi * q / 2)
    p.off[:, 0] += 0.06 * p.H * np.sin(np.pi * q / 2 + np.pi / 2)
    p.spine(0, 0, 12 * np.sin(np.pi * q / 2))
    for s, o in (("main", 0), ("off", np.pi)):
        p.arm(s, 25 + 20 * np.sin(np.pi * q / 2 + o), 30, 0, 70)


def _running_man(p, u, rng):
    n = 4
    ph = 2 * np.pi * n * u
    for s, o in (("L", 0.0), ("R", np.pi)):
        up = np.maximum(0, np.sin(ph + o))
        p.leg(s, 60 * up - 15 * (1 - up), knee=90 * up + 5)
        p.arm(s, 30 + 45 * np.sin(ph + o + np.pi), 10, 0, 90)
    p.off[:, 1] += 0.02 * p.H * np.abs(np.sin(ph))
    p.spine(8)


def _serve(p, u, rng):
    toss = hold(u, 0.1, 0.35, 0.45, 0.7)
    p.arm("off", 6 + 154 * toss, 60, 0, 10)
    e = keys(u, (0.1, 6), (0.35, 140), (0.5, 150), (0.6, 175), (0.75, 40), (0.92, 6))
    p.arm("main", e, keys(u, (0.1, 90), (0.35, 80), (0.6, 20), (0.92, 90)), 0,
          keys(u, (0.1, 8), (0.35, 120), (0.5, 140), (0.6, 5), (0.92, 8)))
    bend = keys(u, (0.3, 0), (0.5, 1), (0.58, 0), (0.92, 0))
    p.legs(30 * bend, 45 * bend)
    p.off[:, 1] += 0.05 * p.H * np.sin(np.pi * np.clip((u - 0.56) / 0.1, 0, 1))
    p.spine(keys(u, (0.4, 0), (0.5, -15), (0.7, 30), (0.92, 0)), 0, keys(u, (0.3, 0), (0.5, -30), (0.7, 20), (0.92, 0)))


# ---------------------------------------------------------------- primitives: still, daily, seated


def _still(p, u, rng):
    p.spine(0, 2 * cyc(u, 0.5, rng.uniform(0, 6)), 0)
    p.neck(3 * cyc(u, 0.7, rng.uniform(0, 6)), 8 * cyc(u, 0.4, rng.uniform(0, 6)))


def _talk_hands(p, u, rng, amp=1.0):
    for s in ("main", "off"):
        ph = rng.uniform(0, 6, 3)
        p.arm(s, 20 + amp * (12 + 10 * cyc(u, 2.3, ph[0])), 40 + 20 * cyc(u, 1.1, ph[1]), 0,
              70 + amp * 25 * cyc(u, 3.1, ph[2]))
    p.neck(6 * cyc(u, 2.0, 1.0), 15 * cyc(u, 0.6, 2.0))


def _talking(p, u, rng):
    _talk_hands(p, u, rng)


def _talk_couch(p, u, rng):
    p.seat()
    p.hinge(-15)
    _talk_hands(p, u, rng, 0.8)


def _relax_couch(p, u, rng):
    p.seat()
    p.leg("R", 60, 10, 0, 30)
    p.hinge(-25)
    for s in ("main", "off"):
        p.arm(s, 25 + 3 * cyc(u, 0.3), 30, 0, 50)
    p.neck(-10 + 4 * cyc(u, 0.25), 10 * cyc(u, 0.2))


def _computer(p, u, rng):
    p.seat()
    for s, o in (("main", 0), ("off", 1.0)):
        p.arm(s, 30 + 2 * cyc(u, 5, o), 15, 0, 95 + 3 * cyc(u, 7, o))
    p.arm("main", 30 + 20 * hold(u, 0.4, 0.45, 0.55, 0.6), 15 + 40 * hold(u, 0.4, 0.45, 0.55, 0.6), 0, 95)
    p.neck(12, 5 * cyc(u, 0.3))
    p.spine(8)


def _phone_talk(p, u, rng):
    _hand_to_head(p, u, rng, target=_EAR, hold_span=(0.02, 0.12, 0.9, 0.98), neck=(5, 0, 10))
    p.neck(5 + 5 * cyc(u, 1.3), 15 * cyc(u, 0.4), 10)
    p.arm("off", 6 + 20 * hold(u, 0.3, 0.4, 0.6, 0.7) * (1 + cyc(u, 3)), 60, 0, 30)


def _drinking(p, u, rng):
    n = rng.integers(2, 4)
    d = np.maximum(0, np.sin(np.pi * n * u)) ** 0.6
    _toward(p, "main", d, _MOUTH, rest=(20, 30, 0, 80))
    p.neck(-20 * d ** 3)


def _rinse(p, u, rng):
    _drinking(p, u, rng)
    spit = hold(u, 0.6, 0.7, 0.85, 0.95)
    p.spine(35 * spit)
    p.neck(-20 * hold(u, 0.2, 0.3, 0.5, 0.6) + 20 * spit)


def _brush(p, u, rng):
    w = hold(u, 0.05, 0.15, 0.85, 0.95)
    _toward(p, "main", w, _MOUTH, wiggle=(0, 0, w * 12 * cyc(u, 12), w * 4 * cyc(u, 12, 1.0)))
    p.neck(w * 10, 5 * cyc(u, 0.5))


def _lenses(p, u, rng):
    w = hold(u, 0.1, 0.25, 0.8, 0.92)
    _toward(p, "main", w, _EYE, wiggle=(0, 0, 0, w * 3 * cyc(u, 2)))
    _toward(p, "off", w, _OFF_FACE)
    p.neck(w * 20, 0, w * 5)


def _whiteboard(p, u, rng):
    p.rot[:, 0] += 160                     # facing the board, back to the sensor
    w = hold(u, 0.05, 0.15, 0.9, 0.97)
    p.arm("main", 6 + w * (95 + 8 * cyc(u, 6)), 90 - w * (80 - 40 * u + 8 * cyc(u, 6, 1.5)), 0, 8 + w * 35)
    p.off[:, 0] -= 0.4 * u
    p.neck(-5)


def _chop(p, u, rng):
    p.spine(15)
    p.neck(30)
    p.arm("main", 35, 20, 0, 85 + 18 * np.abs(cyc(u, 6)))
    p.arm("off", 30, 0, 0, 95)


def _stir(p, u, rng):
    p.spine(12)
    p.neck(30)
    p.arm("main", 35 + 8 * cyc(u, 5, np.pi / 2), 20 + 18 * cyc(u, 5), 0, 85)
    p.arm("off", 25, 10, 0, 70)


def _pills(p, u, rng):
    p.neck(30)
    for s in ("main", "off"):
        p.arm(s, 28, -5, 0, 105)
    w = hold(u, 0.2, 0.3, 0.7, 0.8)
    p.arm("main", 28, -5, 40 * w * cyc(u, 5), 105)


def _random(p, u, rng):
    k = np.linspace(0, 1, 6)
    vals = {n: rng.uniform(lo, hi, 6) for n, lo, hi in (("e1", 0, 120), ("a1", 0, 90), ("b1", 0, 120),
                                                          ("e2", 0, 100), ("a2", 0, 90), ("b2", 0, 120),
                                                          ("fl", -5, 35), ("tw", -25, 25), ("nt", -40, 40))}
    f = {n: keys(u, *zip(k, v)) for n, v in vals.items()}
    p.arm("main", f["e1"], f["a1"], 0, f["b1"])
    p.arm("off", f["e2"], f["a2"], 0, f["b2"])
    p.spine(f["fl"], 0, f["tw"])
    p.neck(0, f["nt"])


def _no_activity(p, u, rng):
    _still(p, u, rng)
    p.arm("main", 6, 90, 0, 8 + 10 * hold(u, 0.4, 0.5, 0.6, 0.7))


# ---------------------------------------------------------------- primitives: elderly gestures (seated)


def _seated(builder: Builder) -> Builder:
    def build(p, u, rng):
        p.seat()
        builder(p, u, rng)
    return build


def _sweep(p, u, rng, elev):
    n, w = rng.integers(2, 4), hold(u, 0.1, 0.25, 0.8, 0.92)
    p.arm("main", 6 + w * (elev - 6), 90 - w * (60 + 30 * cyc(u, n)), 0, 8 + w * 25)


def _help(p, u, rng):
    _sweep(p, u, rng, 95)


def _perform_task(p, u, rng):
    _sweep(p, u, rng, 55)


def _lift_gesture(p, u, rng, up=True):
    n = 2
    w = hold(u, 0.0, 0.25, 0.75, 1.0)
    d = 0.5 - 0.5 * np.cos(2 * np.pi * n * u)
    e = (40 + 50 * d) if up else (90 - 50 * d)
    for s in ("main", "off"):
        p.arm(s, 6 + w * (e - 6), 90 - w * 80, w * (-40 if up else 40), 8 + w * 60)
    p.hinge(w * (15 if up else 5))


def _want_stand(p, u, rng):
    _lift_gesture(p, u, rng, True)


def _want_sit(p, u, rng):
    _lift_gesture(p, u, rng, False)


def _come_closer(p, u, rng):
    n, w = rng.integers(2, 4), hold(u, 0.1, 0.25, 0.8, 0.92)
    p.arm("main", 6 + w * 54, 90 - w * 80, 0, 8 + w * (50 + 35 * cyc(u, n)))


def _come_here(p, u, rng):
    n, w = rng.integers(2, 4), hold(u, 0.1, 0.25, 0.8, 0.92)
    p.arm("main", 6 + w * 100, 90 - w * 40, 0, 8 + w * (65 + 45 * cyc(u, n)))


def _lets_go(p, u, rng):
    s = keys(u, (0.1, 0), (0.3, 0.3), (0.5, 1), (0.65, 0.3), (0.8, 1), (0.92, 0))
    p.arm("main", 6 + 90 * s, 90 - 80 * hold(u, 0.1, 0.3, 0.8, 0.92), 0, 8 + 60 * (1 - s) * hold(u, 0.1, 0.3, 0.8, 0.92))


def _park(p, u, rng):
    n, w = 2, hold(u, 0.1, 0.25, 0.8, 0.92)
    p.arm("main", 6 + w * (45 - 15 * (0.5 + 0.5 * cyc(u, n))), 90 - w * 30, w * 30, 8 + w * 20, w * 30)


# ---------------------------------------------------------------- registry

_S = MotionSpec
_KARD = (
    _S("Horizontal arm wave", _wave_horizontal, 3.0), _S("High arm wave", _wave_high, 3.0),
    _S("Two hand wave", _two_hand_wave, 3.0), _S("Catch Cap", _catch_cap, 2.5), _S("High throw", _high_throw, 4.0),
    _S("Draw X", _draw_x, 4.5), _S("Draw Tick", _draw_tick, 3.5), _S("Toss Paper", _toss_paper, 2.5),
    _S("Forward Kick", _forward_kick, 2.5), _S("Side Kick", _side_kick, 2.5), _S("Take Umbrella", _umbrella, 4.5),
    _S("Bend", _bend, 3.5), _S("Hand Clap", _clap, 3.0), _S("Walk", _walk, 3.3), _S("Phone Call", _phone, 3.5),
    _S("Drink", _drink, 3.0), _S("Sit down", _sit_down, 3.0), _S("Stand up", _stand_up, 3.0),
)
_CAD60 = (
    _S("still", _still, 6.0), _S("talking on the phone", _phone_talk, 8.0),
    _S("writing on whiteboard", _whiteboard, 8.0), _S("drinking water", _drinking, 8.0),
    _S("rinsing mouth with water", _rinse, 8.0), _S("brushing teeth", _brush, 8.0),
    _S("wearing contact lenses", _lenses, 8.0), _S("talking on couch", _talk_couch, 8.0),
    _S("relaxing on couch", _relax_couch, 8.0), _S("cooking (chopping)", _chop, 8.0),
    _S("cooking (stirring)", _stir, 8.0), _S("opening pill container", _pills, 6.0),
    _S("working on computer", _computer, 8.0), _S("random", _random, 8.0),
)
_SERVICE = (
    _S("Hello", _hello, 3.0), _S("Stop", _stop, 3.0), _S("Call", _call, 3.0), _S("Pointing", _pointing, 3.0),
    _S("Going", _going, 5.0), _S("Coming", _coming, 4.0), _S("No Activity", _no_activity, 3.0),
)
_GESTURES = tuple(_S(n, _seated(b), d) for n, b, d in (
    ("Help", _help, 3.0), ("WantStandUp", _want_stand, 3.0), ("PerformTask", _perform_task, 3.0),
    ("WantSitDown", _want_sit, 3.0), ("ComeCloser", _come_closer, 3.0), ("ComeHere", _come_here, 3.0),
    ("LetsGo", _lets_go, 3.5), ("Park", _park, 3.0)))
_UP_DOWN, _BOX, _RUNNING_MAN = (_S("up-down", _up_down, 4.0, True), _S("box step", _box_step, 4.0, True),
                                _S("running man", _running_man, 4.0, True))
_DANCE = (_S("jump", _jump, 4.0, True), _S("spin", _spin, 3.0, True), _S("Thomas total spin", _thomas, 7.0, True),
          _UP_DOWN, _BOX, _RUNNING_MAN)
_DLSAM = (_S("walking", _walking, 10.0), _S("sitting", _sitting, 10.0), _S("talking", _talking, 10.0),
          _S("up-down", _up_down, 10.0, True), _S("box step", _box_step, 10.0, True),
          _S("running man", _running_man, 10.0, True), _S("squatting", _squat, 10.0), _S("throwing", _throwing, 3.5),
          _S("serving", _serve, 3.5))

MOTIONS: dict[str, dict[str, MotionSpec]] = {
    name: {s.name: s for s in specs}
    for name, specs in (("kard", _KARD), ("cad60", _CAD60), ("service", _SERVICE), ("gestures", _GESTURES),
                        ("dance", _DANCE), ("dlsam", _DLSAM))
}
# Class names per dataset, in the dataset's own order (KARD a01..a18; paper 002's footnote order; ...).
CLASSES: dict[str, tuple[str, ...]] = {name: tuple(m) for name, m in MOTIONS.items()}
DLSAM_CATEGORY: dict[str, str] = {"walking": "daily", "sitting": "daily", "talking": "daily", "up-down": "dance",
                                  "box step": "dance", "running man": "dance", "squatting": "sport",
                                  "throwing": "sport", "serving": "sport"}

# ---------------------------------------------------------------- generation with variation

_TEMPO = {"slow": 1.5, "normal": 1.0, "fast": 0.67}
_UPPER = [_I[n] for n in SIM_JOINTS if n.endswith(("shoulder", "elbow", "wrist")) or n in ("spine", "chest",
                                                                                              "upper_neck", "head")]
# hinge joints (elbow, wrist) vary in flexion only
_NOISE_MASK = np.array([[0.0, 1.0, 0.0] if SIM_JOINTS[j].endswith(("elbow", "wrist")) else [1.0, 1.0, 1.0]
                        for j in _UPPER])
_FLIP = np.arange(len(SIM_JOINTS))
for _a, _b in SIM.flip_pairs:
    _FLIP[_a], _FLIP[_b] = _b, _a
_MIRROR_SIGN = np.array([[1.0 if ax == "x" else -1.0 for ax in order] for order in EULER])  # (J, 3)


def _mirror(p: Pose) -> None:
    """Left-handed performance: swap sides, negate rotations about y and z (reflection x → -x)."""
    p.ang = p.ang[:, _FLIP] * _MIRROR_SIGN
    p.rot[:, 0] *= -1
    p.rot[:, 2] *= -1
    p.off[:, 0] *= -1


def generate(spec: MotionSpec, subject: SubjectProfile, rng: np.random.Generator, *, fps: float = 30.0,
             tempo: str = "normal", position: tuple[float, float] = (0.0, 0.0), facing: float = 0.0) -> Motion:
    """One take of ``spec`` by ``subject``, world frame (metres, Y up, floor at 0).

    ``position`` is the nominal (x, z) of the pelvis and ``facing`` the yaw in radians (0 faces world +Z).
    """
    if tempo not in _TEMPO:
        raise ValueError(f"tempo must be one of {', '.join(_TEMPO)}, got {tempo!r}")
    # The performer's own way of doing this class, the same in every repetition (style), then take-to-take
    # variation on top: speed, idle lead-in and lead-out, a monotone time warp, excursion, posture.
    style = np.random.default_rng([subject.style_seed, *spec.name.encode()])
    speed = subject.speed * float(np.clip(style.normal(1.0, 0.08) * rng.normal(1.0, 0.05), 0.75, 1.3))
    dur = spec.duration / speed * (_TEMPO[tempo] if spec.rhythmic else 1.0)
    pre, post = rng.uniform(0.2, 1.0, 2)
    T = max(2, int(round((pre + dur + post) * fps)))
    t = np.arange(T) / fps
    u = np.clip((t - pre) / dur, 0.0, 1.0)
    warp = float(np.clip(style.uniform(-0.3, 0.3) + rng.uniform(-0.1, 0.1), -0.4, 0.4))
    u = u + warp * np.sin(2 * np.pi * u) / (2 * np.pi)                        # monotone: |warp| < 1
    body = subject.body()
    p = Pose(u, subject.stature)
    rest = p.ang.copy()
    spec.build(p, u, rng)
    amp = subject.amplitude * float(np.clip(rng.normal(1.0, 0.06), 0.85, 1.15))
    gain = np.ones((len(SIM_JOINTS), 1))
    gain[_UPPER] = np.clip(style.normal(1.0, 0.15, (len(_UPPER), 1)), 0.6, 1.4)   # per-joint excursion style
    p.ang = rest + amp * gain * (p.ang - rest)
    p.off *= np.array([amp, amp, 1.0 if spec.name in ("Coming", "Going") else amp])
    p.rot[:, 1:] *= amp
    # Posture offsets and slow drift: no two takes hold a pose identically.
    p.ang[:, _UPPER] += (style.normal(0.0, 5.0, (len(_UPPER), 3)) + rng.normal(0.0, 3.0, (len(_UPPER), 3))) * _NOISE_MASK
    for _ in range(2):
        f, ph = rng.uniform(0.1, 0.5), rng.uniform(0, 2 * np.pi, (len(_UPPER), 3))
        p.ang[:, _UPPER] += 2.0 * np.sin(2 * np.pi * f * t[:, None, None] + ph) * _NOISE_MASK
    if subject.elderly:
        p.ang[:, [_I["spine"], _I["chest"]], 1] += subject.stoop / 2
        p.ang[:, [_I["upper_neck"], _I["head"]], 1] -= subject.stoop / 3
        for s in ("left", "right"):
            p.ang[:, _I[f"{s}_knee"], 1] += subject.stoop * 0.4
            p.ang[:, _I[f"{s}_hip"], 1] -= subject.stoop * 0.3
    if subject.handedness == "left":
        _mirror(p)
    p.finish_ankles()
    ang = np.radians(p.ang)
    if subject.tremor_hz > 0:
        # an angular tremor at elbow and wrist of ~tremor_amp at the hand (lever: forearm + hand)
        lever = float(np.linalg.norm(body.offsets[_I["left_wrist"]]) + np.linalg.norm(body.offsets[_I["left_hand"]]))
        for s in ("left", "right"):
            ph = rng.uniform(0, 2 * np.pi, 2)
            fm = subject.tremor_hz * (1 + 0.05 * np.sin(2 * np.pi * 0.3 * t + ph[1]))
            tr = subject.tremor_amp / lever * np.sin(2 * np.pi * np.cumsum(fm) / fps + ph[0])
            ang[:, _I[f"{s}_elbow"], 1] += tr
            ang[:, _I[f"{s}_wrist"], 2] += 0.7 * tr
    yaw0 = facing
    rot = np.radians(p.rot)
    rot[:, 0] += yaw0
    c, s = np.cos(yaw0), np.sin(yaw0)
    off = p.off.copy()
    root = np.stack([position[0] + c * off[:, 0] + s * off[:, 2], np.zeros(T),
                     position[1] - s * off[:, 0] + c * off[:, 2]], -1)
    joints = forward_kinematics(body, ang, root, rot)
    # Rest on the floor: the lowest contact point sits on its sole; lift (jumps) comes on top.
    lowest = joints[:, list(p.contacts), 1].min(axis=1) - 0.010 * subject.stature
    shift = -lowest + off[:, 1]
    joints[..., 1] += shift[:, None]
    root[:, 1] = shift
    return Motion(angles=ang, root_pos=root, root_rot=rot, joints=joints)
