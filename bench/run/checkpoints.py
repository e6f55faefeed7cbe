"""Which fitted models a stored cell used, and packs of them for another machine (``bench checkpoints``).

Every cell's record says per fold what its model was (``provenance.fits``, written by the runner from
:func:`bench.core.cache.fit_log`): trained in the run, loaded from the checkpoint cache, a zoo checkpoint, or
nothing to fit; with the cache files it read or wrote and their sha256. From that:

- :func:`needed` lists the checkpoint files a set of records used;
- :func:`write_pack` gathers them from this machine's cache into one tar (``MANIFEST.json`` first, then
  ``checkpoints/<file>``), each checked against the sha256 its records name;
- :func:`install_pack` puts a pack's files into another machine's cache, so the same cells there load every
  fold's model instead of training it (the suite "with checkpoints", inference only);
- :func:`ship` writes them into a checkpoint folder with the pack's manifest: ``models/checkpoints``, which a
  clone's runs read when their cache lacks a model (:mod:`bench.core.shipped`).

A pack is read as hostile input: uncompressed tar only, regular members with plain names, each no larger than the
manifest says and no larger than :data:`MAX_FILE_BYTES`, its sha256 checked before anything is written; each file
lands in the cache atomically, so an interrupted install leaves whole files or none.

>>> rec_fits = [{"how": "loaded", "files": [{"file": "a.pt", "how": "loaded", "sha256": "ab", "bytes": 3}]},
...             {"how": "zoo", "files": []}]
>>> summary(rec_fits)
'loaded 1, zoo 1'
"""

from __future__ import annotations

import hashlib
import io
import json
import tarfile
from collections import Counter
from pathlib import Path
from typing import Iterable, Sequence

from bench.core import safe_io
from bench.core.cache import checkpoint_dir
from bench.core.shipped import FORMAT, MANIFEST, MAX_FILE_BYTES, MAX_MANIFEST, VERSION, parse_manifest, shipped_dir
from bench.core.errors import ConfigError
from bench.core.files import atomic_write_bytes
from bench.core.hashing import bytes_hash
from bench.core.types import RunRecord

__all__ = ["record_fits", "summary", "needed", "inventory", "write_pack", "ship", "install_pack", "FORMAT",
           "MAX_FILE_BYTES", "MAX_MEMBERS"]

MAX_MEMBERS = 100_000
_NESTED = ("inference_provenance", "offline_provenance")   # a re-scored or streamed record keeps its source's


def record_fits(record: RunRecord) -> list[dict[str, object]] | None:
    """The record's per-fold fits (the computing run's, through re-scoring and streaming), or None when the
    record predates them."""
    prov: object = record.provenance
    while isinstance(prov, dict):
        if isinstance(prov.get("fits"), list):
            return prov["fits"]
        prov = next((prov[k] for k in _NESTED if isinstance(prov.get(k), dict)), None)
    return None


def summary(fits: Sequence[dict[str, object]] | None) -> str:
    """``"trained 6"``, ``"loaded 5, trained 1"``, ``"zoo 1"``, ...: how many folds' models were made how."""
    if fits is None:
        return "not recorded"
    counts = Counter(str(f.get("how")) for f in fits)
    return ", ".join(f"{how} {n}" for how, n in sorted(counts.items())) or "no folds"


def needed(records: Iterable[tuple[str | Path, RunRecord]]) -> dict[str, dict[str, object]]:
    """``file -> {"sha256", "bytes", "records"}`` over the cache files that the records' folds read or wrote
    (``records``: ``(stem or record path, record)`` pairs, e.g. ``Store.records()``). A file two records name with
    different contents is refused (the cache holds one file per name)."""
    out: dict[str, dict[str, object]] = {}
    for where, rec in records:
        stem = where.stem if isinstance(where, Path) else where
        for fold in record_fits(rec) or []:
            for entry in fold.get("files", []) or []:
                name, sha = entry.get("file"), entry.get("sha256")
                if not isinstance(name, str) or not isinstance(sha, str):
                    continue              # fitted with the cache off: nothing to pack
                have = out.setdefault(name, {"sha256": sha, "bytes": entry.get("bytes"), "records": []})
                if have["sha256"] != sha:
                    raise ConfigError(f"checkpoint {name}: record {stem} names sha256 {sha[:12]}, another record "
                                      f"{have['records'][0]} names {str(have['sha256'])[:12]}; pack them apart")
                if stem not in have["records"]:
                    have["records"].append(stem)  # type: ignore[union-attr]
    return dict(sorted(out.items()))


def _sha_file(path: Path) -> str:
    h = hashlib.sha256()
    safe_io.update_hash(h, path)
    return h.hexdigest()


def _locate(name: str, cache: Path, also: Path | None = None) -> Path | None:
    """Where a run would read checkpoint ``name``: this cache's file, else the shipped folder's (else ``also``'s),
    else None."""
    for folder in (cache, shipped_dir(), also):
        if folder is not None and (folder / name).is_file():
            return folder / name
    return None


def inventory(files: dict[str, dict[str, object]], cache: Path | None = None) -> list[dict[str, object]]:
    """Per needed file: ``state`` "present" (in the cache with the records' sha256), "shipped" (not in the cache;
    in the shipped checkpoints with that sha256), "different" (the file a run would read has other contents) or
    "missing"."""
    cache = checkpoint_dir() if cache is None else cache
    rows = []
    for name, info in files.items():
        path = _locate(name, cache)
        state = ("missing" if path is None else "different" if _sha_file(path) != info["sha256"]
                 else "present" if path.parent == cache else "shipped")
        rows.append({"file": name, "bytes": info["bytes"], "records": len(info["records"]), "state": state})  # type: ignore[arg-type]
    return rows


def _gather(files: dict[str, dict[str, object]], cache: Path, also: Path | None = None) -> dict[str, bytes]:
    """Each file's bytes (from the cache, else the shipped folder), each checked against its records' sha256."""
    data, problems = {}, []
    for name, info in files.items():              # each file read once: checked here, written by the caller
        path = _locate(name, cache, also)
        blob = path.read_bytes() if path is not None else None
        if blob is None or bytes_hash(blob, None) != info["sha256"]:
            problems.append((name, "missing" if blob is None else "different"))
        else:
            data[name] = blob
    if problems:
        (name, state), more = problems[0], f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ConfigError(f"checkpoint {name} is {state} in {cache}{more}: the records' checkpoints "
                          f"must be in this machine's cache to pack them (run the cells here first)")
    return data


def _manifest_doc(files: dict[str, dict[str, object]], data: dict[str, bytes],
                  about: dict[str, object] | None) -> dict[str, object]:
    return {"format": FORMAT, "version": VERSION, **(about or {}),
            "files": [{"file": name, "sha256": info["sha256"], "bytes": len(data[name]),
                       "records": info["records"]} for name, info in files.items()]}


def _manifest_bytes(manifest: dict[str, object]) -> bytes:
    return (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()


def write_pack(files: dict[str, dict[str, object]], out: Path, *, cache: Path | None = None,
               about: dict[str, object] | None = None) -> dict[str, object]:
    """Write the pack of ``files`` (from :func:`needed`) to ``out`` atomically; returns its manifest. Every file
    must be in the cache (or the shipped folder) with the sha256 its records name (else one error naming it)."""
    data = _gather(files, checkpoint_dir() if cache is None else cache)
    manifest = _manifest_doc(files, data, about)
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.PAX_FORMAT) as tar:
        _add(tar, MANIFEST, _manifest_bytes(manifest))
        for name in files:
            _add(tar, f"checkpoints/{name}", data[name])
    atomic_write_bytes(Path(out), buf.getvalue())
    return manifest


def ship(files: dict[str, dict[str, object]], folder: Path, *, cache: Path | None = None,
         about: dict[str, object] | None = None, prune: bool = True) -> dict[str, object]:
    """Make ``folder`` the shipped checkpoints of ``files``: each written atomically (an unchanged file is left
    as it is), ``MANIFEST.json`` written last. ``prune`` (shipping a whole store): checkpoint files no longer
    needed are removed; else (shipping some records) the folder's other listed files are kept in the manifest.
    Returns the manifest with ``"written"`` and ``"removed"`` counts beside it (not in the file)."""
    folder = Path(folder)
    files = dict(files)
    if not prune and (folder / MANIFEST).is_file():
        doc = json.loads((folder / MANIFEST).read_bytes())
        listed = parse_manifest(doc, str(folder))
        for entry in doc["files"]:
            name = entry["file"]
            if name not in files and (folder / name).is_file():
                files[name] = {**listed[name], "records": list(entry.get("records") or [])}
        files = dict(sorted(files.items()))
    data = _gather(files, checkpoint_dir() if cache is None else cache, also=folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = 0
    for name, blob in data.items():
        target = folder / name
        if target.is_file() and _sha_file(target) == files[name]["sha256"]:
            continue
        atomic_write_bytes(target, blob)
        written += 1
    removed = 0
    for old in sorted(folder.iterdir()) if prune else []:
        if old.is_file() and old.suffix in (".pt", ".npz") and old.name not in data:
            old.unlink()
            removed += 1
    manifest = _manifest_doc(files, data, about)
    atomic_write_bytes(folder / MANIFEST, _manifest_bytes(manifest))
    return {**manifest, "written": written, "removed": removed}


def _add(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mode, info.mtime = len(data), 0o644, 0      # canonical: the same files give the same bytes
    tar.addfile(info, io.BytesIO(data))


def _manifest(raw: bytes, where: str) -> dict[str, dict[str, object]]:
    try:
        doc = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{where}: {MANIFEST} is not JSON ({exc})") from None
    return parse_manifest(doc, where)


def install_pack(pack: Path, *, cache: Path | None = None) -> dict[str, int]:
    """Install ``pack``'s checkpoints into the cache; returns counts of "installed", "replaced" (a file of the
    same name with other contents) and "present" (already there, the same). Nothing is written until a file's
    size and sha256 match its manifest entry; the whole pack is checked to be complete before it returns."""
    pack = Path(pack)
    cache = checkpoint_dir() if cache is None else cache
    where = str(pack)
    counts = {"installed": 0, "replaced": 0, "present": 0}
    try:
        tar = tarfile.open(pack, mode="r:")     # uncompressed only: no decompression to bound
    except FileNotFoundError:
        raise ConfigError(f"{where}: no such file") from None
    except (tarfile.TarError, OSError) as exc:
        raise ConfigError(f"{where}: expected an uncompressed tar made by bench checkpoints pack ({exc})") from None
    seen: set[str] = set()
    with tar:
        files: dict[str, dict[str, object]] | None = None
        try:
            for n, member in enumerate(tar):
                if n >= MAX_MEMBERS:
                    raise ConfigError(f"{where}: more than {MAX_MEMBERS} members")
                if not member.isreg():
                    raise ConfigError(f"{where}: member {member.name!r:.80}: expected a regular file")
                if files is None:
                    if member.name != MANIFEST or member.size > MAX_MANIFEST:
                        raise ConfigError(f"{where}: the first member must be {MANIFEST} (at most {MAX_MANIFEST} "
                                          f"bytes), found {member.name!r:.80}")
                    files = _manifest(_read(tar, member, member.size, where), where)
                    continue
                name = member.name.removeprefix("checkpoints/")
                entry = files.get(name) if member.name.startswith("checkpoints/") else None
                if entry is None or name in seen:
                    raise ConfigError(f"{where}: member {member.name!r:.80} is not a file its {MANIFEST} lists "
                                      f"(or is there twice)")
                if member.size != entry["bytes"]:
                    raise ConfigError(f"{where}: member {member.name}: {member.size} bytes, its manifest says "
                                      f"{entry['bytes']}")
                data = _read(tar, member, int(entry["bytes"]), where)  # type: ignore[arg-type]
                if bytes_hash(data, None) != entry["sha256"]:
                    raise ConfigError(f"{where}: member {member.name}: sha256 differs from its manifest (a damaged "
                                      f"pack); nothing of this file was installed")
                seen.add(name)
                target = cache / name
                if target.is_file():
                    if _sha_file(target) == entry["sha256"]:
                        counts["present"] += 1
                        continue
                    counts["replaced"] += 1
                else:
                    counts["installed"] += 1
                atomic_write_bytes(target, data)
        except (tarfile.TarError, EOFError) as exc:
            raise ConfigError(f"{where}: the tar is damaged or cut short ({exc})") from None
    if files is None:
        raise ConfigError(f"{where}: an empty pack (no {MANIFEST})")
    missing = sorted(set(files) - seen)
    if missing:
        raise ConfigError(f"{where}: {len(missing)} file(s) its {MANIFEST} lists are not in it, first {missing[0]} "
                          f"(a pack cut short?); the {len(seen)} complete file(s) before it were installed")
    return counts


def _read(tar: tarfile.TarFile, member: tarfile.TarInfo, limit: int, where: str) -> bytes:
    fh = tar.extractfile(member)
    if fh is None:
        raise ConfigError(f"{where}: member {member.name!r:.80} cannot be read")
    data = fh.read(limit + 1)
    if len(data) != member.size or len(data) > limit:
        raise ConfigError(f"{where}: member {member.name!r:.80}: expected {member.size} bytes, read {len(data)} "
                          f"(a pack cut short?)")
    return data
