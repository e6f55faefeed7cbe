"""Dataset adapters, one module per dataset, plus synthetic/ (the simulator).

>>> from bench.datasets import load
>>> eps = load("aistpp")                 # the shipped sample, or --data-root / $BENCH_DATA/aistpp
>>> eps[0].joints3d.shape
(720, 17, 3)
"""

from __future__ import annotations

import os

__all__ = ["load"]


def load(name: str, root: str | os.PathLike[str] | None = None) -> list:
    """The episodes of registered dataset ``name`` (``root``: its folder; default ``$BENCH_DATA/NAME`` or the sample)."""
    from bench.datasets.registry import datasets

    return datasets.get(name)(root=root).episodes()
