"""What the learned methods share: torch checkpoints (their bytes, written atomically, read back checked) and
how torch is made deterministic. The checkpoint cache itself (folder, file names, load-or-fit) is
:mod:`bench.core.cache`."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

from bench.core.cache import load_or_fit

__all__ = ["deterministic_torch", "torch_bytes", "save_checkpoint", "load_checkpoint", "fit_cached"]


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


def torch_bytes(blob: dict) -> bytes:
    """The bytes ``torch.save`` writes for ``blob`` (what :func:`save_checkpoint` writes)."""
    import io

    import torch

    buf = io.BytesIO()
    torch.save(blob, buf)
    return buf.getvalue()


def save_checkpoint(path: Path, blob: dict) -> None:
    """``torch.save`` of ``blob`` to ``path``, written atomically (a reader never sees half a checkpoint)."""
    from bench.core.files import atomic_write_bytes

    atomic_write_bytes(Path(path), torch_bytes(blob))


def load_checkpoint(path: Path, name: str, version: str) -> dict:
    """The blob :func:`save_checkpoint` wrote for method ``name``; a checkpoint of another version is refused."""
    import torch

    from bench.core.errors import MethodError

    import io

    from bench.core import safe_io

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


def fit_cached(method, path: Path, train: Callable[[], None]) -> bool:
    """``method``'s fit through the checkpoint cache (:func:`bench.core.cache.load_or_fit`); True when it loaded.

    For the methods whose fit fills the method itself: ``method.load(path)`` when the cache holds a checkpoint
    it can load; else ``train()``, then ``method.checkpoint_bytes()`` (what ``method.save`` writes) written to
    ``path`` atomically. A checkpoint that fails to load is set aside and the method trained again. With
    ``method.use_cache`` False the cache is neither read nor written.
    """
    _, loaded = load_or_fit(path, train, serialise=lambda _: method.checkpoint_bytes(), deserialise=method.load,
                            use_cache=method.use_cache)
    return loaded
