"""hold-last: the reference every fusion method must beat.

The upper body comes straight from the real-time stream; every other joint holds the last full-body frame that
has arrived. Before the first full-body frame arrives those joints are unknown (NaN).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bench.methods.base import Method
from bench.methods.fusion_common import FusionInputs, fusion_inputs
from bench.core.types import Episode, Prediction

__all__ = ["HoldLast"]


@dataclass(frozen=True, slots=True)
class HoldLastConfig:
    """hold-last has no parameters."""


def _frame(inp: FusionInputs, k: int) -> np.ndarray:
    """The pose output at frame ``k`` using only what has arrived: (J, 3) metres."""
    m = k - inp.delay_frames
    pose = inp.full[m].copy() if m >= 0 else np.full(inp.full.shape[1:], np.nan)
    pose[inp.upper_index] = inp.upper[k]
    return pose


class HoldLast(Method):
    """Upper body from the real-time stream, the rest held from the last delayed full-body frame."""

    name = "hold-last"
    version = "1"
    tasks = ("fusion",)
    Config = HoldLastConfig

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        out = []
        for ep in episodes:
            inp = fusion_inputs(ep)
            d = inp.delay_frames
            pred = np.full_like(inp.full, np.nan)                   # (T, J, 3)
            pred[d:] = inp.full[: inp.num_frames - d] if d > 0 else inp.full
            pred[:, inp.upper_index] = inp.upper
            out.append(Prediction(episode_id=ep.id, joints3d=pred))
        return out

    def latency_step(self, episode: Episode):
        inp = fusion_inputs(episode)
        k = inp.num_frames - 1
        return lambda: _frame(inp, k)
