"""What the learned methods share: where checkpoints live and how torch is made deterministic."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

__all__ = ["checkpoint_dir", "deterministic_torch", "save_checkpoint", "load_checkpoint", "load_cached",
           "cached_npz", "set_aside"]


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

    import io

    from bench import safe_io

    data = safe_io.read_bytes(path, kind="checkpoint", error=safe_io.file_error(MethodError))
    try:
        blob = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - weights_only refuses code; anything else is corrupt
        raise MethodError(f"{path}: expected a {name} checkpoint, it is unreadable ({type(exc).__name__}: "
                          f"{str(exc)[:120]})") from None
    if not isinstance(blob, dict):
        raise MethodError(f"{path}: expected a {name} checkpoint (a dict), found {type(blob).__name__}")
    if "name" in blob and blob["name"] != name:
        raise MethodError(f"{path}: expected a {name} checkpoint, got {blob['name']!r}")
    if blob.get("version") != version:
        raise MethodError(f"{path}: checkpoint of {name} version {blob.get('version')}, expected {version}")
    return blob


def set_aside(path: Path, why: BaseException) -> Path:
    """Rename an unreadable cache file to ``<name>.corrupt`` (kept for inspection, never read again) and say so
    on stderr; the caller then recomputes it."""
    import sys

    aside = path.with_name(path.name + ".corrupt")
    try:
        os.replace(path, aside)
    except OSError:
        pass
    print(f"warning: cached {path.name} could not be loaded ({type(why).__name__}: {str(why)[:120]}); set aside as "
          f"{aside.name}, computing it again", file=sys.stderr, flush=True)
    return aside


def load_cached(method, path: Path) -> bool:
    """Load ``method``'s cached checkpoint at ``path`` into it (``method.load``); True when it did.

    A missing file gives False; a corrupt, truncated or foreign one is set aside (:func:`set_aside`) and gives
    False, so the caller trains again instead of failing on every run until the file is deleted by hand.
    """
    if not path.is_file():
        return False
    try:
        method.load(path)
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - any failure to read a cache file means: recompute
        set_aside(path, exc)
        return False
    return True


def cached_npz(path: Path, keys: tuple[str, ...] = ()) -> dict | None:
    """The arrays of a cached ``.npz`` (cached fits, features), or None when it is missing, or unreadable or
    lacks one of ``keys`` (then it is set aside and the caller computes it again)."""
    from bench import safe_io
    from bench.errors import BenchError

    path = Path(path)
    if not path.is_file():
        return None
    try:
        arrays = safe_io.load_npz(path)
    except BenchError as exc:
        set_aside(path, exc)
        return None
    missing = [k for k in keys if k not in arrays]
    if missing:
        set_aside(path, KeyError(", ".join(missing)))
        return None
    return arrays
