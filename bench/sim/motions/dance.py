"""Paper 000's dance moves: jump, spin, Thomas flair and the three rhythm steps D-LSAM's dance category shares.

All are rhythmic: the tempo scales their duration.
"""

from __future__ import annotations

import numpy as np

from bench.sim.body import FOOT_CONTACTS, HAND_CONTACTS
from bench.sim.motions.primitives import MotionSpec, hold, keys, progress

__all__ = ["SPECS", "up_down", "box_step", "running_man"]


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


def up_down(p, u, rng):
    n = 4
    b = 0.5 - 0.5 * np.cos(2 * np.pi * n * u)
    p.legs(28 * b, 45 * b)
    p.hinge(12 * b)
    for s, o in (("main", 0), ("off", np.pi)):
        p.arm(s, 15 + 15 * np.sin(2 * np.pi * n * u + o), 40, 0, 60 + 20 * b)
    p.neck(8 * b)


def box_step(p, u, rng):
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


def running_man(p, u, rng):
    n = 4
    ph = 2 * np.pi * n * u
    for s, o in (("L", 0.0), ("R", np.pi)):
        up = np.maximum(0, np.sin(ph + o))
        p.leg(s, 60 * up - 15 * (1 - up), knee=90 * up + 5)
        p.arm(s, 30 + 45 * np.sin(ph + o + np.pi), 10, 0, 90)
    p.off[:, 1] += 0.02 * p.H * np.abs(np.sin(ph))
    p.spine(8)


_S = MotionSpec
SPECS: tuple[MotionSpec, ...] = (
    _S("jump", _jump, 4.0, True), _S("spin", _spin, 3.0, True), _S("Thomas total spin", _thomas, 7.0, True),
    _S("up-down", up_down, 4.0, True), _S("box step", box_step, 4.0, True), _S("running man", running_man, 4.0, True),
)
