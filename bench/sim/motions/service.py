"""Paper 003's service-robot interaction set: six interactive activities plus "No Activity".

Hello / call and coming / going are deliberately close, as in the real data.
"""

from __future__ import annotations

import numpy as np

from bench.sim.motions.primitives import JOINT, MotionSpec, cyc, gait, hold, ramp, still

__all__ = ["SPECS"]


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


def _coming(p, u, rng):
    gait(p, u, 2)
    p.off[:, 2] -= 0.82 * p.H * 2   # ends on the nominal spot, in front of the sensor


def _going(p, u, rng):
    p.rot[:, 0] += 180 * ramp(u, 0.05, 0.35)                    # turn round on the spot ...
    gait(p, u, 2.5, start=0.35, direction=-1.0)                 # ... then walk away (forward is -z of the start)
    st = hold(u, 0.05, 0.1, 0.3, 0.35) * np.maximum(0, np.sin(2 * np.pi * 3 * u))
    p.ang[:, JOINT["left_hip"], 1] -= 25 * st                   # small steps while turning
    p.ang[:, JOINT["left_knee"], 1] += 40 * st


def _no_activity(p, u, rng):
    still(p, u, rng)
    p.arm("main", 6, 90, 0, 8 + 10 * hold(u, 0.4, 0.5, 0.6, 0.7))


_S = MotionSpec
SPECS: tuple[MotionSpec, ...] = (
    _S("Hello", _hello, 3.0), _S("Stop", _stop, 3.0), _S("Call", _call, 3.0), _S("Pointing", _pointing, 3.0),
    _S("Going", _going, 5.0), _S("Coming", _coming, 4.0), _S("No Activity", _no_activity, 3.0),
)
