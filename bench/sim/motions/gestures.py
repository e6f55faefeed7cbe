"""Paper 002's eight gestures of elderly rollator users, performed seated.

Help / perform task are deliberately close, as in the real data: the same sweep at two heights.
"""

from __future__ import annotations

import numpy as np

from bench.datasets.gestures import NO_COMMAND
from bench.sim.motions.primitives import (EYE, JOINT, MOUTH, Builder, MotionSpec, Pose, cyc, hand_to_head, hold,
                                         keys)

__all__ = ["SPECS", "NO_COMMAND", "command_take"]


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


# ---------------------------------------------------------------- continuous command takes (gesture spotting)



def _no_command(p, u, rng):
    """Seated between commands, now and then a movement that is not a command (a hand to the face, a hand moved
    on the lap, a look to the side) of the kind a spotter must not take for one; the head and trunk drift of the
    whole take comes on top (:func:`command_take`)."""
    kind = int(rng.integers(0, 4))
    a = float(rng.uniform(0.15, 0.45))
    span = (a, a + 0.12, a + 0.3, a + 0.42)
    if kind == 0:
        hand_to_head(p, u, rng, target=(MOUTH, EYE)[int(rng.integers(0, 2))], hold_span=span)
    elif kind == 1:
        w = hold(u, *span)
        p.arm("main" if rng.random() < 0.5 else "off", 6 + w * rng.uniform(15, 30), 90 - w * rng.uniform(30, 60), 0,
              8 + w * rng.uniform(25, 50))
    elif kind == 2:
        w = hold(u, *span)
        p.neck(0, w * rng.choice([-1.0, 1.0]) * rng.uniform(25, 45), 0)


def command_take(rng: np.random.Generator, idle_s: tuple[float, float] = (2.0, 6.0)
                 ) -> tuple[MotionSpec, list[tuple[str, int, int]]]:
    """One continuous take: the eight commands in a random order, each between command-free stretches of
    ``idle_s`` seconds (uniform). Returns the spec and a list that its build fills with the take's segments
    ``(label, first frame, last frame)`` (every frame in exactly one, idle stretches labelled :data:`NO_COMMAND`),
    in frame order, where :func:`~bench.sim.motions.variation.generate` puts them after its time warp."""
    order = [SPECS[i] for i in rng.permutation(len(SPECS))]
    parts: list[tuple[str, Builder, float]] = []
    for spec in order:
        parts.append((NO_COMMAND, _seated(_no_command), float(rng.uniform(*idle_s))))
        parts.append((spec.name, spec.build, spec.duration))
    parts.append((NO_COMMAND, _seated(_no_command), float(rng.uniform(*idle_s))))
    total = sum(d for _, _, d in parts)
    bounds = np.concatenate([[0.0], np.cumsum([d for _, _, d in parts]) / total])
    segments: list[tuple[str, int, int]] = []

    def build(p, u, rng):
        segments.clear()
        # the frames of segment k: its phase span; the lead-in (u = 0) and lead-out (u = 1) join the idle ends
        which = np.clip(np.searchsorted(bounds, u, side="right") - 1, 0, len(parts) - 1)
        for k, (name, builder, _) in enumerate(parts):
            rows = np.flatnonzero(which == k)
            if rows.size == 0:
                continue
            lu = np.clip((u[rows] - bounds[k]) / (bounds[k + 1] - bounds[k]), 0.0, 1.0)
            sub = Pose(lu, p.H)
            builder(sub, lu, rng)
            p.ang[rows], p.off[rows], p.rot[rows] = sub.ang, sub.off, sub.rot
            segments.append((name, int(rows[0]), int(rows[-1])))
        # the slow drift of head and trunk of someone sitting (as `still`), over the whole take so that it
        # carries across the joins: amplitudes in degrees, rates in Hz of the take's nominal time
        t = u * total
        for joints, axis, amp, hz in ((("upper_neck", "head"), 2, 8.0, 0.1), (("upper_neck", "head"), 1, 3.0, 0.17),
                                      (("spine", "chest"), 0, 2.0, 0.12)):
            wave = amp / 2 * np.sin(2 * np.pi * hz * t + rng.uniform(0, 2 * np.pi))
            for j in joints:
                p.ang[:, JOINT[j], axis] += wave

    return MotionSpec("command-take", build, total), segments
