"""The registry entry of a metric: its spec (name, direction, unit) and the function that computes it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from bench.core.errors import MetricError

if TYPE_CHECKING:      # bench.core.types costs a command that only scores files about 13 ms to import
    from bench.core.types import Direction, MetricSpec

__all__ = ["Metric", "check_same_shape"]


@dataclass(frozen=True, slots=True)
class Metric:
    """A registered metric. ``fn`` is the pure function; ``spec`` is what the tables and the gate need."""

    name: str
    direction: Direction
    unit: str
    description: str
    fn: Callable[..., object] | None = None  # None: a reported metric no single function computes
    reference: str = ""  # the implementation it must match, where there is one

    @property
    def spec(self) -> MetricSpec:
        from bench.core.types import MetricSpec

        return MetricSpec(self.name, self.direction, self.unit, self.description)


def check_same_shape(pred: np.ndarray, target: np.ndarray, expected: str) -> None:
    if pred.shape != target.shape:
        raise MetricError(f"expected predictions and targets of the same shape {expected}, "
                          f"got {pred.shape} and {target.shape}")
