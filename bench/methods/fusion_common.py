"""What every fusion method needs: the two streams of an episode and what is known at each frame.

A fusion episode carries an ``upper`` stream (real-time, a joint subset) and a ``full`` stream (all joints,
``delay`` seconds late). At output frame ``k`` a causal method may use ``upper[:k+1]`` and ``full[:k-D+1]``,
where ``D = round(delay * fps)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.core.errors import MethodError
from bench.core.types import Episode

__all__ = ["FusionInputs", "fusion_inputs"]


@dataclass(frozen=True, slots=True, eq=False)
class FusionInputs:
    upper: np.ndarray              # (T, Ju, 3) metres, real-time
    upper_index: np.ndarray        # (Ju,) skeleton indices of the upper-stream joints
    full: np.ndarray               # (T, J, 3) metres, measured at frame k, available at frame k + delay_frames
    delay_frames: int              # D
    upper_std: float               # metres per axis, as the sensor states (None -> method default)
    full_std: float
    fps: float

    @property
    def num_frames(self) -> int:
        return self.full.shape[0]


def fusion_inputs(ep: Episode) -> FusionInputs:
    try:
        up, full = ep.stream("upper"), ep.stream("full")
    except KeyError as exc:
        raise MethodError(f"fusion methods need 'upper' and 'full' streams: {exc.args[0]}") from None
    if up.joints.shape[0] != full.joints.shape[0]:
        raise MethodError(f"episode {ep.id!r}: expected streams on one frame grid, got {up.joints.shape[0]} "
                          f"upper and {full.joints.shape[0]} full frames")
    if full.joints.shape[1] != ep.skeleton.num_joints:
        raise MethodError(f"episode {ep.id!r}: full stream has {full.joints.shape[1]} joints, "
                          f"skeleton {ep.skeleton.name} has {ep.skeleton.num_joints}")
    return FusionInputs(
        upper=up.joints, upper_index=np.asarray(up.joint_index), full=full.joints,
        delay_frames=int(round((full.delay - up.delay) * ep.fps)),
        upper_std=up.noise_std if up.noise_std is not None else float("nan"),
        full_std=full.noise_std if full.noise_std is not None else float("nan"),
        fps=ep.fps,
    )
