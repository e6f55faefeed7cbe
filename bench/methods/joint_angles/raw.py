"""angles-raw: hip and knee angles straight from the noisy 3D joints (paper 002, section 3.5)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bench.methods.base import Method
from bench.methods.joint_angles.common import angle_prediction, raw_angles
from bench.geometry.angles import hip_knee_specs, joint_angles
from bench.core.types import Episode, Prediction

__all__ = ["AnglesRaw", "AnglesRawConfig"]


@dataclass(frozen=True, slots=True)
class AnglesRawConfig:
    """angles-raw has no parameters: the confidence threshold is the task's (its epsilon)."""


class AnglesRaw(Method):
    """Angles by vector algebra from the noisy joints; confidence = min of the three joints' confidences."""

    name = "angles-raw"
    version = "1"
    tasks = ("joint-angles",)
    Config = AnglesRawConfig

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        return [angle_prediction(ep, *raw_angles(ep)) for ep in episodes]

    def latency_step(self, episode: Episode):
        specs = hip_knee_specs(episode.skeleton)
        frame = np.asarray(episode.joints3d[-1:], dtype=np.float64)           # (1, J, 3) metres
        return lambda: joint_angles(frame, specs)
