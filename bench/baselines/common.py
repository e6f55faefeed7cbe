"""What the learned methods share: where checkpoints live and how torch is made deterministic."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

__all__ = ["checkpoint_dir", "deterministic_torch", "save_checkpoint", "load_checkpoint"]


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


def save_checkpoint(path: Path, blob: dict) -> None:
    """``torch.save`` of ``blob`` to ``path``, written atomically (a reader never sees half a checkpoint)."""
    import io

    import torch

    from bench.results import atomic_write_bytes

    buf = io.BytesIO()
    torch.save(blob, buf)
    atomic_write_bytes(Path(path), buf.getvalue())


def load_checkpoint(path: Path, name: str, version: str) -> dict:
    """The blob :func:`save_checkpoint` wrote for method ``name``; a checkpoint of another version is refused."""
    import torch

    from bench.errors import MethodError

    blob = torch.load(Path(path), map_location="cpu", weights_only=True)
    if "name" in blob and blob["name"] != name:
        raise MethodError(f"{path}: expected a {name} checkpoint, got {blob['name']!r}")
    if blob.get("version") != version:
        raise MethodError(f"{path}: checkpoint of {name} version {blob.get('version')}, expected {version}")
    return blob
