"""Paper 002's eight gestures of elderly rollator users, performed seated.

Help / perform task are deliberately close, as in the real data: the same sweep at two heights.
"""

from __future__ import annotations

import numpy as np

from bench.sim.motions.primitives import Builder, MotionSpec, cyc, hold, keys

__all__ = ["SPECS"]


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


SPECS: tuple[MotionSpec, ...] = tuple(MotionSpec(n, _seated(b), d) for n, b, d in (
    ("Help", _help, 3.0), ("WantStandUp", _want_stand, 3.0), ("PerformTask", _perform_task, 3.0),
    ("WantSitDown", _want_sit, 3.0), ("ComeCloser", _come_closer, 3.0), ("ComeHere", _come_here, 3.0),
    ("LetsGo", _lets_go, 3.5), ("Park", _park, 3.0)))
