"""CAD-60's 14 daily activities, in the dataset's order, from standing still to random movement."""

from __future__ import annotations

import numpy as np

from bench.sim.motions.primitives import (
    EAR,
    EYE,
    MOUTH,
    OFF_FACE,
    MotionSpec,
    cyc,
    hand_to_head,
    hold,
    keys,
    still,
    talk_hands,
    toward,
)

__all__ = ["SPECS"]


def _phone_talk(p, u, rng):
    hand_to_head(p, u, rng, target=EAR, hold_span=(0.02, 0.12, 0.9, 0.98), neck=(5, 0, 10))
    p.neck(5 + 5 * cyc(u, 1.3), 15 * cyc(u, 0.4), 10)
    p.arm("off", 6 + 20 * hold(u, 0.3, 0.4, 0.6, 0.7) * (1 + cyc(u, 3)), 60, 0, 30)


def _whiteboard(p, u, rng):
    p.rot[:, 0] += 160                     # facing the board, back to the sensor
    w = hold(u, 0.05, 0.15, 0.9, 0.97)
    p.arm("main", 6 + w * (95 + 8 * cyc(u, 6)), 90 - w * (80 - 40 * u + 8 * cyc(u, 6, 1.5)), 0, 8 + w * 35)
    p.off[:, 0] -= 0.4 * u
    p.neck(-5)


def _drinking(p, u, rng):
    n = rng.integers(2, 4)
    d = np.maximum(0, np.sin(np.pi * n * u)) ** 0.6
    toward(p, "main", d, MOUTH, rest=(20, 30, 0, 80))
    p.neck(-20 * d ** 3)


def _rinse(p, u, rng):
    _drinking(p, u, rng)
    spit = hold(u, 0.6, 0.7, 0.85, 0.95)
    p.spine(35 * spit)
    p.neck(-20 * hold(u, 0.2, 0.3, 0.5, 0.6) + 20 * spit)


def _brush(p, u, rng):
    w = hold(u, 0.05, 0.15, 0.85, 0.95)
    toward(p, "main", w, MOUTH, wiggle=(0, 0, w * 12 * cyc(u, 12), w * 4 * cyc(u, 12, 1.0)))
    p.neck(w * 10, 5 * cyc(u, 0.5))


def _lenses(p, u, rng):
    w = hold(u, 0.1, 0.25, 0.8, 0.92)
    toward(p, "main", w, EYE, wiggle=(0, 0, 0, w * 3 * cyc(u, 2)))
    toward(p, "off", w, OFF_FACE)
    p.neck(w * 20, 0, w * 5)


def _talk_couch(p, u, rng):
    p.seat()
    p.hinge(-15)
    talk_hands(p, u, rng, 0.8)


def _relax_couch(p, u, rng):
    p.seat()
    p.leg("R", 60, 10, 0, 30)
    p.hinge(-25)
    for s in ("main", "off"):
        p.arm(s, 25 + 3 * cyc(u, 0.3), 30, 0, 50)
    p.neck(-10 + 4 * cyc(u, 0.25), 10 * cyc(u, 0.2))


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


def _computer(p, u, rng):
    p.seat()
    for s, o in (("main", 0), ("off", 1.0)):
        p.arm(s, 30 + 2 * cyc(u, 5, o), 15, 0, 95 + 3 * cyc(u, 7, o))
    p.arm("main", 30 + 20 * hold(u, 0.4, 0.45, 0.55, 0.6), 15 + 40 * hold(u, 0.4, 0.45, 0.55, 0.6), 0, 95)
    p.neck(12, 5 * cyc(u, 0.3))
    p.spine(8)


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


_S = MotionSpec
SPECS: tuple[MotionSpec, ...] = (
    _S("still", still, 6.0), _S("talking on the phone", _phone_talk, 8.0),
    _S("writing on whiteboard", _whiteboard, 8.0), _S("drinking water", _drinking, 8.0),
    _S("rinsing mouth with water", _rinse, 8.0), _S("brushing teeth", _brush, 8.0),
    _S("wearing contact lenses", _lenses, 8.0), _S("talking on couch", _talk_couch, 8.0),
    _S("relaxing on couch", _relax_couch, 8.0), _S("cooking (chopping)", _chop, 8.0),
    _S("cooking (stirring)", _stir, 8.0), _S("opening pill container", _pills, 6.0),
    _S("working on computer", _computer, 8.0), _S("random", _random, 8.0),
)
