"""Input arrays checked once: numbers as float64, or a MetricError that says what was found."""

from __future__ import annotations

import numpy as np

from bench.core.errors import MetricError

__all__ = ["as_float_array"]


def as_float_array(x: object, name: str) -> np.ndarray:
    """``x`` as a float64 array, or a MetricError that says what was found."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MetricError(f"{name}: expected an array of numbers, got {type(x).__name__} ({exc})") from None
    return arr
