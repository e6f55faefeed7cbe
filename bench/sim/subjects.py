"""Simulated performers: body size, limb ratios, movement speed and amplitude, handedness, age.

Elderly subjects move more slowly and with smaller excursions, stand slightly stooped, and have a postural
tremor of a few hertz and a few millimetres at the hand (physiological and essential tremor lie in 4-12 Hz;
parkinsonian rest tremor in 4-6 Hz; Deuschl et al., Mov. Disord. 1998).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np

from bench.sim.body import Body, make_body
from bench.sensors.streams import episode_rng

__all__ = ["SubjectProfile", "sample_subjects"]


@dataclass(frozen=True, slots=True)
class SubjectProfile:
    """One performer. Factors are relative to a young adult of average build (1.0)."""

    id: str                                   # e.g. "s01"
    stature: float                            # metres
    arm_ratio: float = 1.0                    # arm length factor vs the anthropometric table
    leg_ratio: float = 1.0                    # leg length factor (trunk compensates, stature is kept)
    shoulder_ratio: float = 1.0               # shoulder breadth factor
    speed: float = 1.0                        # tempo factor: >1 performs faster (shorter takes)
    amplitude: float = 1.0                    # excursion factor applied to every joint angle about rest
    handedness: Literal["right", "left"] = "right"
    elderly: bool = False
    stoop: float = 0.0                        # degrees of extra trunk flexion at rest
    tremor_hz: float = 0.0                    # tremor frequency, Hz (0: none)
    tremor_amp: float = 0.0                   # tremor amplitude at the hand, metres
    style_seed: int = 0                       # keys the performer's own way of doing each class (consistent
                                              # across repetitions): per-joint excursion, posture, timing

    def __post_init__(self) -> None:
        if not 0.5 < self.stature < 2.5 or self.speed <= 0 or self.amplitude <= 0:
            raise ValueError(f"SubjectProfile needs 0.5 < stature < 2.5 m, speed > 0 and amplitude > 0, got {self}")
        if self.handedness not in ("right", "left"):
            raise ValueError(f"handedness must be 'right' or 'left', got {self.handedness!r}")

    def body(self) -> Body:
        return make_body(self.stature, arm_ratio=self.arm_ratio, leg_ratio=self.leg_ratio,
                         shoulder_ratio=self.shoulder_ratio)

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def sample_subjects(n: int, seed: int, elderly_fraction: float = 0.0, *, left_handed: float = 0.1) -> list[SubjectProfile]:
    """``n`` subjects ``s01 .. sNN``; the first ``round(n * elderly_fraction)`` are elderly.

    Each subject draws from its own generator keyed by (seed, index), so subject k is the same whatever ``n``
    (given the same elderly flag).
    """
    if n < 1:
        raise ValueError(f"expected at least one subject, got {n}")
    if not 0.0 <= elderly_fraction <= 1.0:
        raise ValueError(f"elderly_fraction must be in [0, 1], got {elderly_fraction}")
    n_old = int(round(n * elderly_fraction))
    out = []
    for k in range(n):
        sid = f"s{k + 1:02d}"
        rng = episode_rng(seed, sid, "subject")
        old = k < n_old
        # Young adults about 1.72 +- 0.08 m (KARD: 1.50-1.85 m); older adults shorter on average.
        stature = float(np.clip(rng.normal(1.64 if old else 1.72, 0.07 if old else 0.08), 1.45, 1.98))
        arm, leg, sh = (float(np.clip(rng.normal(1.0, 0.03), 0.92, 1.08)) for _ in range(3))
        if old:
            speed = float(np.clip(rng.normal(0.70, 0.06), 0.5, 0.85))
            amp = float(np.clip(rng.normal(0.75, 0.06), 0.55, 0.9))
            stoop = float(rng.uniform(6.0, 16.0))
            tremor_hz, tremor_amp = float(rng.uniform(4.0, 6.5)), float(rng.uniform(0.002, 0.006))
        else:
            speed = float(np.clip(rng.normal(1.0, 0.08), 0.8, 1.25))
            amp = float(np.clip(rng.normal(1.0, 0.07), 0.8, 1.2))
            stoop, tremor_hz, tremor_amp = 0.0, 0.0, 0.0
        hand = "left" if rng.random() < left_handed else "right"
        out.append(SubjectProfile(sid, stature, arm, leg, sh, speed, amp, hand, old, stoop, tremor_hz, tremor_amp,
                                  int(rng.integers(0, 2**31))))
    return out
