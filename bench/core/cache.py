"""The on-disk cache: where it lives, how a fitted model's file is named, and load-or-fit.

Layout under :func:`cache_root` (``$BENCH_CACHE``, else ``~/.cache/hri-bench``)::

    checkpoints/<method>-<config hash>-<training fingerprint>-s<seed>.<pt|npz>   fitted models (fit_path)
    checkpoints/<stage>-<key>.pt                                                staged fits (cache_path)
    checkpoints/dense-traj-features/<key>.npz                                  per-video features
    synth/<set>-<key>/                                                         generated simulated sets

:func:`load_or_fit` is the one load-or-train step: a cached file is read back with the caller's
``deserialise``; a missing one is fitted and written whole or not at all (:func:`bench.core.files.atomic_write_bytes`
of ``serialise``'s bytes); a file that fails to load is set aside (:func:`set_aside`) and the value fitted again,
so a corrupt cache never fails every later run. A model missing from the cache is looked up in the shipped
checkpoints (:mod:`bench.core.shipped`, ``models/checkpoints``) before it is fitted: read from there, never
copied, and logged as loaded with ``"source": "shipped"``.

>>> fit_path("m", "c0ffee", "f00d", 3).name, cache_path("wae", "k", suffix=".pt").name
('m-c0ffee-f00d-s3.pt', 'wae-k.pt')
>>> import tempfile
>>> p = Path(tempfile.mkdtemp()) / "fit.bin"
>>> load_or_fit(p, lambda: b"fitted", serialise=bytes, deserialise=lambda q: q.read_bytes())
(b'fitted', False)
>>> load_or_fit(p, lambda: b"other", serialise=bytes, deserialise=lambda q: q.read_bytes())
(b'fitted', True)
>>> _ = p.write_bytes(b"not a number")        # a corrupt file: set aside, fitted again
>>> load_or_fit(p, lambda: b"7", serialise=bytes, deserialise=lambda q: int(q.read_bytes()))
(b'7', False)
>>> sorted(q.name for q in p.parent.iterdir())
['fit.bin', 'fit.bin.corrupt']
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, TypeVar

from bench.core.files import atomic_write_bytes
from bench.core.hashing import bytes_hash

__all__ = ["cache_root", "checkpoint_dir", "cache_path", "fit_path", "set_aside", "load_cached", "load_or_fit",
           "npz_bytes", "fit_log"]

T = TypeVar("T")
_MISSING = object()
_FIT_LOGS: list[list[dict[str, object]]] = []   # the open fit_log() lists, innermost last


@contextmanager
def fit_log() -> Iterator[list[dict[str, object]]]:
    """Collect what each :func:`load_or_fit` of a model (not of cached features) did while the block runs: one
    ``{"file", "how", "sha256", "bytes"}`` per fit, ``how`` "loaded" (read from the cache) or "trained" (fitted
    now, then written; ``file`` None when the cache was off). ``file`` is the name under :func:`checkpoint_dir`,
    which is what ``bench checkpoints`` packs and installs. Nested logs each see the fits of their block.

    >>> import tempfile; os.environ["BENCH_CACHE"] = tempfile.mkdtemp()
    >>> with fit_log() as log:
    ...     _ = load_or_fit(fit_path("m", "c", "f", 0, ".bin"), lambda: b"w", serialise=bytes,
    ...                     deserialise=lambda p: p.read_bytes())
    ...     _ = load_or_fit(fit_path("m", "c", "f", 0, ".bin"), lambda: b"w", serialise=bytes,
    ...                     deserialise=lambda p: p.read_bytes())
    >>> [(e["file"], e["how"], e["bytes"]) for e in log]
    [('m-c-f-s0.bin', 'trained', 1), ('m-c-f-s0.bin', 'loaded', 1)]
    >>> del os.environ["BENCH_CACHE"]
    """
    entries: list[dict[str, object]] = []
    _FIT_LOGS.append(entries)
    try:
        yield entries
    finally:
        _FIT_LOGS.remove(entries)


def _log_fit(path: Path | None, how: str, data: bytes | None, source: str | None = None) -> None:
    if not _FIT_LOGS:
        return
    name = None
    if path is not None:
        try:
            name = path.relative_to(checkpoint_dir()).as_posix()
        except ValueError:
            name = path.name
    entry = {"file": name, "how": how, "sha256": None if data is None else bytes_hash(data, None),
             "bytes": None if data is None else len(data)}
    if source is not None:
        entry["source"] = source
    for entries in _FIT_LOGS:
        entries.append(dict(entry))


def cache_root() -> Path:
    """``$BENCH_CACHE``, else ``~/.cache/hri-bench`` (an empty ``$BENCH_CACHE`` counts as unset)."""
    root = os.environ.get("BENCH_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "hri-bench"


def checkpoint_dir() -> Path:
    """``<cache>/checkpoints``: fitted models and cached features (simulated data sits beside, in synth/)."""
    return cache_root() / "checkpoints"


def cache_path(*parts: object, suffix: str) -> Path:
    """``<cache>/checkpoints/<part>-<part>-...<suffix>``."""
    return checkpoint_dir() / ("-".join(str(p) for p in parts) + suffix)


def fit_path(method: str, config_hash: str, fingerprint: str, seed: int, suffix: str = ".pt") -> Path:
    """The file of ``method``'s fit with this config hash on training data of this fingerprint at ``seed``."""
    return cache_path(method, config_hash, fingerprint, f"s{seed}", suffix=suffix)


def set_aside(path: Path, why: BaseException) -> Path:
    """Rename an unreadable cache file to ``<name>.corrupt`` (kept for inspection, never read again) and say so
    on stderr; the caller then recomputes it."""
    aside = path.with_name(path.name + ".corrupt")
    try:
        os.replace(path, aside)
    except OSError:
        pass
    print(f"warning: cached {path.name} could not be loaded ({type(why).__name__}: {str(why)[:120]}); set aside as "
          f"{aside.name}, computing it again", file=sys.stderr, flush=True)
    return aside


def _load(path: Path, deserialise: Callable[[Path], T]) -> object:
    if not path.is_file():
        return _MISSING
    try:
        return deserialise(path)
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - any failure to read a cache file means: recompute
        set_aside(path, exc)
        return _MISSING


def load_cached(path: Path, deserialise: Callable[[Path], T]) -> tuple[bool, T | None]:
    """``(True, deserialise(path))``, or ``(False, None)`` when the file is missing or fails to load (any
    exception: it is then set aside)."""
    value = _load(Path(path), deserialise)
    return (False, None) if value is _MISSING else (True, value)  # type: ignore[return-value]


def npz_bytes(**arrays: object) -> bytes:
    """The bytes ``np.savez`` writes for ``arrays``, in the order given (a serialiser for :func:`load_or_fit`)."""
    import io

    import numpy as np

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _load_shipped(path: Path, deserialise: Callable[[Path], T]) -> object:
    """The model of cache file ``path`` from the shipped checkpoints (:mod:`bench.core.shipped`), or _MISSING
    when none is listed under its name or the listed one cannot be used (warned: the caller trains instead)."""
    from bench.core import shipped

    try:
        name = path.relative_to(checkpoint_dir()).as_posix()
    except ValueError:
        return _MISSING
    try:
        found = shipped.listed(name)
        if found is None:
            return _MISSING
        where, entry = found
        data = where.read_bytes()
        if len(data) != entry["bytes"] or bytes_hash(data, None) != entry["sha256"]:
            raise ValueError(f"{len(data)} bytes with another sha256 than its {shipped.MANIFEST} lists")
        value = deserialise(where)
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - an unusable shipped file means: train instead
        print(f"warning: shipped checkpoint {name} could not be used ({type(exc).__name__}: {str(exc)[:160]}); "
              f"training it instead", file=sys.stderr, flush=True)
        return _MISSING
    _log_fit(path, "loaded", data, source="shipped")
    return value


def load_or_fit(path: Path, fit: Callable[[], T], *, serialise: Callable[[T], bytes],
                deserialise: Callable[[Path], T], use_cache: bool = True, model: bool = True) -> tuple[T, bool]:
    """``(value, loaded)``: the cached value at ``path`` (``loaded`` True), else ``fit()``, written atomically as
    ``serialise(value)``. ``deserialise`` reads the file at a path and raises on anything it cannot use; such a
    file is set aside and the value fitted again. ``use_cache=False`` neither reads nor writes the cache.
    ``model`` False for cached intermediate results (features), which :func:`fit_log` does not list."""
    path = Path(path)
    if use_cache:
        hit, value = load_cached(path, deserialise)
        if hit:
            if model and _FIT_LOGS:
                try:
                    _log_fit(path, "loaded", path.read_bytes())
                except OSError:
                    _log_fit(path, "loaded", None)
            return value, True  # type: ignore[return-value]
        if model:
            value = _load_shipped(path, deserialise)
            if value is not _MISSING:
                return value, True  # type: ignore[return-value]
    value = fit()
    data = None
    if use_cache:
        data = serialise(value)
        atomic_write_bytes(path, data)
    if model:
        _log_fit(path if use_cache else None, "trained", data)
    return value, False
