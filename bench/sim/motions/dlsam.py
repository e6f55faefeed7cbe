"""D-LSAM's daily, dance and sport motions (10 s takes, but for the throw and the serve).

The dance category performs the dance set's rhythm steps at D-LSAM's take length.
"""

from __future__ import annotations

import numpy as np

from bench.sim.motions.dance import box_step, running_man, up_down
from bench.sim.motions.primitives import MotionSpec, Pose, gait, hold, keys, overarm, sit_motion, talk_hands

__all__ = ["SPECS", "DLSAM_CATEGORY"]


def _walking(p, u, rng):  # D-LSAM: 10 s walking around a circle
    gait(p, u, 8, stride=0.0)
    yaw = 360 * u * rng.choice([-1, 1])
    p.rot[:, 0] += yaw
    r, th = 1.3, np.radians(yaw)
    p.off[:, 0] += r * (1 - np.cos(th)) * np.sign(yaw[-1])
    p.off[:, 2] += r * np.sin(np.abs(th))


def _sitting(p, u, rng):  # D-LSAM "sitting": sit, stay, stand
    sit_motion(p, np.clip(u / 0.4, 0, 1), down=True)
    late = u > 0.6
    v = np.clip((u - 0.6) / 0.4, 0, 1)
    q = Pose(v, p.H)
    sit_motion(q, v, down=False)
    p.ang[late], p.rot[late] = q.ang[late], q.rot[late]


def _talking(p, u, rng):
    talk_hands(p, u, rng)


def _squat(p, u, rng):
    n = 3
    d = 0.5 - 0.5 * np.cos(2 * np.pi * n * u)
    p.legs(100 * d, 120 * d)
    p.hinge(35 * d)
    for s in ("main", "off"):
        p.arm(s, 6 + 84 * d, 90 - 90 * d, 0, 8)


def _throwing(p, u, rng):
    overarm(p, u, rng, 1.3, 25.0)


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


_S = MotionSpec
SPECS: tuple[MotionSpec, ...] = (
    _S("walking", _walking, 10.0), _S("sitting", _sitting, 10.0), _S("talking", _talking, 10.0),
    _S("up-down", up_down, 10.0, True), _S("box step", box_step, 10.0, True),
    _S("running man", running_man, 10.0, True), _S("squatting", _squat, 10.0), _S("throwing", _throwing, 3.5),
    _S("serving", _serve, 3.5),
)
DLSAM_CATEGORY: dict[str, str] = {"walking": "daily", "sitting": "daily", "talking": "daily", "up-down": "dance",
                                  "box step": "dance", "running man": "dance", "squatting": "sport",
                                  "throwing": "sport", "serving": "sport"}
