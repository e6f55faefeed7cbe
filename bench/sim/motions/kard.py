"""KARD's 18 actions, in the dataset's order a01..a18.

Several pairs are deliberately close, as in the real data: high arm wave / two hand wave, drink / phone call,
sit down / stand up (time-reversed).
"""

from __future__ import annotations

import numpy as np

from bench.sim.motions.primitives import (
    EAR,
    MOUTH,
    MotionSpec,
    Pose,
    cyc,
    gait,
    hand_to_head,
    hold,
    keys,
    overarm,
    sit_motion,
    toward,
)

__all__ = ["SPECS"]


# ---------------------------------------------------------------- arms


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


def _phone(p, u, rng):
    hand_to_head(p, u, rng, target=EAR, hold_span=(0.05, 0.25, 0.8, 0.95), neck=(5, 0, 10))


def _drink(p, u, rng):
    hand_to_head(p, u, rng, target=MOUTH, hold_span=(0.1, 0.35, 0.6, 0.85), neck=(-22, 0, 0))


def _catch_cap(p, u, rng):
    up = keys(u, (0.15, 0), (0.35, 1), (0.45, 1), (0.65, 0.3), (0.85, 0.3), (0.95, 0))
    p.arm("main", 6 + up * 140, 90 - up * 60, 0, 8 + up * 20 + hold(u, 0.45, 0.6, 0.85, 0.95) * 80)
    p.neck(-25 * hold(u, 0.15, 0.35, 0.45, 0.6))
    p.spine(-8 * hold(u, 0.15, 0.35, 0.45, 0.6))


def _high_throw(p, u, rng):
    overarm(p, u, rng)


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
        toward(p, s, w, (36, 40 - 55 * closed, -18, 91))   # closed: palms meet in front of the chest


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


# ---------------------------------------------------------------- legs and locomotion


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


def _walk(p, u, rng):
    gait(p, u, 3)


def _sit_down(p, u, rng):
    sit_motion(p, u, down=True)


def _stand_up(p, u, rng):
    sit_motion(p, u, down=False)


_S = MotionSpec
SPECS: tuple[MotionSpec, ...] = (
    _S("Horizontal arm wave", _wave_horizontal, 3.0), _S("High arm wave", _wave_high, 3.0),
    _S("Two hand wave", _two_hand_wave, 3.0), _S("Catch Cap", _catch_cap, 2.5), _S("High throw", _high_throw, 4.0),
    _S("Draw X", _draw_x, 4.5), _S("Draw Tick", _draw_tick, 3.5), _S("Toss Paper", _toss_paper, 2.5),
    _S("Forward Kick", _forward_kick, 2.5), _S("Side Kick", _side_kick, 2.5), _S("Take Umbrella", _umbrella, 4.5),
    _S("Bend", _bend, 3.5), _S("Hand Clap", _clap, 3.0), _S("Walk", _walk, 3.3), _S("Phone Call", _phone, 3.5),
    _S("Drink", _drink, 3.0), _S("Sit down", _sit_down, 3.0), _S("Stand up", _stand_up, 3.0),
)
