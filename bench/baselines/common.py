"""What the learned methods share: where checkpoints live and how torch is made deterministic."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

__all__ = ["checkpoint_dir", "deterministic_torch"]


def checkpoint_dir() -> Path:
    """``$BENCH_CACHE/checkpoints``, else ``~/.cache/hri-bench/checkpoints`` (simulated data sits beside, in synth/)."""
    root = os.environ.get("BENCH_CACHE")
    return (Path(root) if root else Path.home() / ".cache" / "hri-bench") / "checkpoints"


@contextmanager
def deterministic_torch(threads: int = 1, *, warn_only: bool = False) -> Iterator[None]:
    """Deterministic algorithms on ``threads`` intra-op threads (0: leave torch's setting); the caller's settings
    are restored afterwards. The thread count is part of determinism: it changes the order of float sums."""
    import torch

    previous, n = torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()
    torch.use_deterministic_algorithms(True, warn_only=warn_only)
    if threads:
        torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(previous)
        torch.set_num_threads(n)
