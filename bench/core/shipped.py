"""The checkpoints shipped with the checkout (``models/checkpoints/``) and the manifest format they share with
packs (``bench checkpoints pack``).

A checkpoint folder holds fitted models under their cache names (:func:`bench.core.cache.fit_path`) and a
``MANIFEST.json``: ``{"format": "hri-bench-checkpoints", "version": 1, "files": [{"file", "sha256", "bytes",
"records"}, ...], ...}``. The committed folder holds the models of the committed seed-0 cells (``bench
checkpoints ship``), so a fresh clone runs the full suite loading every fold's model instead of training it.

:func:`bench.core.cache.load_or_fit` looks there when its own cache lacks a model's file: a file is used only
when the manifest lists it and its bytes have the listed sha256 (a damaged or altered checkout is warned about
and the model trained instead, never loaded wrong). The folder is read, never written, by runs.

``$BENCH_SHIPPED`` points at another folder; ``BENCH_SHIPPED=off`` turns the lookup off (every model trained or
read from the cache, as before a clone had shipped checkpoints); unset or empty: ``models/checkpoints``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from bench.core import safe_io
from bench.core.errors import ConfigError
from bench.core.paths import REPO_ROOT

__all__ = ["FORMAT", "VERSION", "MANIFEST", "MAX_FILE_BYTES", "SHIPPED_DIR", "shipped_dir", "parse_manifest",
           "manifest_files", "listed"]

FORMAT = "hri-bench-checkpoints"
VERSION = 1
MANIFEST = "MANIFEST.json"
MAX_FILE_BYTES = 1 << 30          # one checkpoint file: 1 GiB at most
MAX_MANIFEST = 16 << 20
SHIPPED_DIR = REPO_ROOT / "models" / "checkpoints"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,199}")
_SHA = re.compile(r"[0-9a-f]{64}")
_READ: dict[tuple[str, int, int], dict[str, dict[str, object]]] = {}   # (folder, mtime, size) -> its manifest


def shipped_dir() -> Path | None:
    """The shipped checkpoint folder: ``$BENCH_SHIPPED`` (``off``: none), else ``models/checkpoints``."""
    env = os.environ.get("BENCH_SHIPPED", "")
    if env.strip().lower() == "off":
        return None
    return Path(env) if env else SHIPPED_DIR


def parse_manifest(doc: object, where: str) -> dict[str, dict[str, object]]:
    """``file -> {"sha256", "bytes"}`` of a parsed manifest; anything else than the format above is one
    :class:`ConfigError` naming ``where`` and the entry."""
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ConfigError(f"{where}: {MANIFEST}: expected \"format\": \"{FORMAT}\"")
    if doc.get("version") != VERSION:
        raise ConfigError(f"{where}: {MANIFEST}: version {doc.get('version')!r}, expected {VERSION}")
    files = doc.get("files")
    if not isinstance(files, list):
        raise ConfigError(f"{where}: {MANIFEST}: \"files\" must be a list")
    out: dict[str, dict[str, object]] = {}
    for i, e in enumerate(files):
        if not isinstance(e, dict):
            raise ConfigError(f"{where}: {MANIFEST}: files[{i}] must be an object")
        name, sha, size = e.get("file"), e.get("sha256"), e.get("bytes")
        if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name:
            raise ConfigError(f"{where}: {MANIFEST}: files[{i}].file must be a plain file name, got {name!r:.80}")
        if not isinstance(sha, str) or not _SHA.fullmatch(sha):
            raise ConfigError(f"{where}: {MANIFEST}: files[{i}].sha256 must be 64 hex digits")
        if not isinstance(size, int) or isinstance(size, bool) or not 0 <= size <= MAX_FILE_BYTES:
            raise ConfigError(f"{where}: {MANIFEST}: files[{i}].bytes must be an integer from 0 to {MAX_FILE_BYTES}")
        if name in out:
            raise ConfigError(f"{where}: {MANIFEST}: files[{i}]: {name} is listed twice")
        out[name] = {"sha256": sha, "bytes": size}
    return out


def manifest_files(folder: Path) -> dict[str, dict[str, object]]:
    """The files ``folder/MANIFEST.json`` lists (empty when the folder has none); read once per version of it."""
    path = Path(folder) / MANIFEST
    try:
        st = path.stat()
    except OSError:
        return {}
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _READ:
        err = safe_io.file_error(ConfigError)
        raw = safe_io.read_bytes(path, kind="json", limit=MAX_MANIFEST, error=err)
        _READ[key] = parse_manifest(safe_io.parse_json(raw, path, error=err), str(folder))
    return _READ[key]


def listed(name: str) -> tuple[Path, dict[str, object]] | None:
    """``(path, manifest entry)`` of the shipped file of cache name ``name``, or None when there is no shipped
    folder, its manifest does not list the name, or the file is absent."""
    folder = shipped_dir()
    if folder is None:
        return None
    entry = manifest_files(folder).get(name)
    path = folder / name
    return (path, entry) if entry is not None and path.is_file() else None
