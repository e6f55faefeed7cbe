"""Reading files that may be hostile: regular files only, a size limit per format, parse errors as one line.

Every reader of user-supplied or cached files goes through here, so that a bad file ends in a
:class:`~bench.core.errors.BenchError` naming it (the CLI prints ``error: ...`` and exits 2) instead of a
traceback, a hang or exhausted memory:

- :func:`read_bytes` opens without blocking and refuses what is not a regular file (a named pipe would block
  forever, ``/dev/zero`` never ends, a directory or a symlink loop is not a file), then refuses a file larger
  than the format's limit before reading it (:data:`LIMITS`).
- :func:`parse_json` turns every way ``json.loads`` can fail into one error: invalid syntax with its line,
  nesting deep enough to exhaust the recursion limit, integers longer than Python's digit limit, non-UTF-8.
- :func:`load_npz` reads an ``.npz`` without pickles and checks each member's header (dtype, shape) against the
  limit before allocating it, so a corrupt archive or a header claiming hundreds of GiB is refused.

The error type is the caller's (``DatasetError`` for data files, ``StoreError`` for the results store, ...).
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any, Callable

import numpy as np
import orjson

from bench.core.errors import BenchError, DatasetError

__all__ = ["LIMITS", "MiB", "open_regular", "update_hash", "read_bytes", "read_text", "parse_json", "read_json", "load_npz", "npz_from_bytes", "file_error"]

MiB = 1 << 20
# Largest file each kind of reader accepts; far above any real file of the format (COCO's train2017 keypoint
# annotations are 238 MiB, a full CAD-60 skeleton file a few MiB, AIST++'s keypoints a few MiB per sequence).
LIMITS: dict[str, int] = {
    "text": 256 * MiB,        # skeleton text files, label lists, CSV
    "json": 1024 * MiB,       # annotations, results, run records, baselines
    "pickle": 2048 * MiB,     # dataset pickles (AIST++, D-LSAM release)
    "npz": 2048 * MiB,        # truth sidecars, mocap, cached fits, stored predictions
    "checkpoint": 2048 * MiB,  # torch checkpoints in the cache
}

ErrorFactory = Callable[..., BenchError]      # (message, path, line=None) -> error


def file_error(cls: type[BenchError] = DatasetError) -> ErrorFactory:
    """An error factory ``(message, path, line=None) -> error`` for ``cls`` (DatasetError takes ``path=`` and
    ``line=``; the others get ``path:line:`` as a prefix)."""
    if cls is DatasetError:
        return lambda message, path, line=None: DatasetError(message, path=path, line=line)
    return lambda message, path, line=None: cls(f"{path}{'' if line is None else f':{line}'}: {message}")


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _size(n: int) -> str:
    return f"{n / MiB:.1f} MiB" if n < 1024 * MiB else f"{n / (1024 * MiB):.1f} GiB"


def open_regular(path: str | os.PathLike[str], *, error: ErrorFactory | None = None):
    """``path`` opened for binary reading, if it is a regular file (opening does not block on a pipe)."""
    p, err = Path(path), error or file_error()
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise err(f"cannot read the file ({exc.strerror or exc})", p) from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise err(f"expected a regular file, found {_kind(st.st_mode)}", p)
    return os.fdopen(fd, "rb")


def update_hash(h, path: str | os.PathLike[str], *, error: ErrorFactory | None = None) -> None:
    """Feed the regular file ``path`` to hash ``h`` in chunks (any size: nothing is held in memory)."""
    err = error or file_error()
    with open_regular(path, error=err) as fh:
        try:
            while chunk := fh.read(16 * MiB):
                h.update(chunk)
        except OSError as exc:
            raise err(f"cannot read the file ({exc.strerror or exc})", Path(path)) from None


def read_bytes(path: str | os.PathLike[str], *, kind: str = "text", limit: int | None = None,
               error: ErrorFactory | None = None) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` (default ``LIMITS[kind]``) bytes of it."""
    p = Path(path)
    err = error or file_error()
    cap = LIMITS[kind] if limit is None else limit
    with open_regular(p, error=err) as fh:
        try:
            size = os.fstat(fh.fileno()).st_size
            if size > cap:
                raise err(f"the file is {_size(size)}, over the {_size(cap)} limit for {kind} files", p)
            chunks, total = [], 0
            while chunk := fh.read(min(16 * MiB, cap + 1 - total)):
                chunks.append(chunk)
                total += len(chunk)
                if total > cap:      # the file grew while being read
                    raise err(f"the file is over the {_size(cap)} limit for {kind} files", p)
        except OSError as exc:
            raise err(f"cannot read the file ({exc.strerror or exc})", p) from None
    return b"".join(chunks)


def _decode(raw: bytes, p: Path, err: ErrorFactory, what: str, encoding: str = "utf-8") -> str:
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise err(f"expected UTF-8 {what}, found byte 0x{raw[exc.start]:02x} at offset {exc.start}", p,
                  line=line) from None


def read_text(path: str | os.PathLike[str], *, kind: str = "text", error: ErrorFactory | None = None) -> str:
    """The UTF-8 text of the regular file ``path`` (see :func:`read_bytes`)."""
    err = error or file_error()
    return _decode(read_bytes(path, kind=kind, error=err), Path(path), err, "text")


def parse_json(text: str | bytes, path: str | os.PathLike[str], *, error: ErrorFactory | None = None) -> Any:
    """``json.loads`` with every failure as one error naming ``path`` (and the line where there is one).

    Bytes go to orjson first (about 2x faster on large annotation and results files; same values: both parse
    numbers correctly rounded). Whatever orjson refuses (a byte-order mark, the NaN and Infinity literals
    Python's json writes, invalid UTF-8, nesting past 1,024) takes the ``json`` path, so what is accepted and
    each error message are ``json.loads``'s. One difference is kept: an integer beyond 64 bits comes back as a
    float (json: an int). No file the harness reads has a use for one, and every reader type-checks its integer
    fields, so such a file is refused either way, with the field named (tests/io/test_parse_json.py).
    """
    p, err = Path(path), error or file_error()
    if isinstance(text, bytes):
        try:
            return orjson.loads(text)
        except orjson.JSONDecodeError:
            pass
        text = _decode(text, p, err, "JSON", "utf-8-sig")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise err(f"invalid JSON: {exc.msg} (column {exc.colno})", p, line=exc.lineno) from None
    except RecursionError:
        raise err("invalid JSON: nested too deeply to read", p) from None
    except ValueError as exc:            # an integer beyond Python's digit limit, and the like
        raise err(f"invalid JSON: {str(exc)[:120]}", p) from None


def read_json(path: str | os.PathLike[str], *, error: ErrorFactory | None = None) -> Any:
    """The parsed JSON of the regular file ``path`` (size limit ``LIMITS["json"]``)."""
    err = error or file_error()
    return parse_json(read_bytes(path, kind="json", error=err), path, error=err)


def load_npz(path: str | os.PathLike[str], *, limit: int | None = None,
             error: ErrorFactory | None = None) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` at ``path`` (no pickles), each member's header checked before it is read.

    A file that is not a zip archive of ``.npy`` members, a member whose header is corrupt or claims more than
    ``limit`` bytes (default ``LIMITS["npz"]``), or a corrupt deflate stream raises one error naming the file.
    """
    p, err = Path(path), error or file_error()
    cap = LIMITS["npz"] if limit is None else limit
    return npz_from_bytes(read_bytes(p, kind="npz", limit=cap, error=err), p, limit=cap, error=err)


def npz_from_bytes(raw: bytes, path: str | os.PathLike[str], *, limit: int | None = None,
                   error: ErrorFactory | None = None) -> dict[str, np.ndarray]:
    """:func:`load_npz` of bytes already read (``path`` names them in errors)."""
    import io
    import zipfile

    p, err = Path(path), error or file_error()
    cap = LIMITS["npz"] if limit is None else limit
    out: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as zf:
            for info in zf.infolist():
                if not info.filename.endswith(".npy"):
                    continue
                if info.file_size > cap:
                    raise err(f"member {info.filename} claims {_size(info.file_size)}, over the {_size(cap)} "
                              "limit", p)
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    read_header = {(1, 0): np.lib.format.read_array_header_1_0,
                                   (2, 0): np.lib.format.read_array_header_2_0}.get(version)
                    if read_header is None:
                        raise err(f"member {info.filename}: unsupported .npy format version {version}", p)
                    shape, fortran, dtype = read_header(fh)
                    if dtype.hasobject:
                        raise err(f"member {info.filename} holds Python objects; expected numeric arrays", p)
                    nbytes = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
                    if nbytes > cap:
                        raise err(f"member {info.filename} claims {_size(nbytes)} ({dtype} {shape}), over the "
                                  f"{_size(cap)} limit", p)
                    data = fh.read(nbytes + 1)
                if len(data) != nbytes:
                    raise err(f"member {info.filename} is truncated: {len(data)} of {nbytes} bytes", p)
                arr = np.frombuffer(data, dtype=dtype)
                arr = arr.reshape(shape[::-1]).T if fortran else arr.reshape(shape)
                out[info.filename[:-4]] = arr.copy()
    except BenchError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, OSError, KeyError, TypeError,
            OverflowError, MemoryError) as exc:
        raise err(f"expected an npz archive of numeric arrays; it is corrupt ({type(exc).__name__}: "
                  f"{str(exc)[:160]})", p) from None
    except Exception as exc:  # zlib.error and friends: any other failure to decode is corruption
        raise err(f"expected an npz archive of numeric arrays; it is corrupt ({type(exc).__name__})", p) from None
    return out
