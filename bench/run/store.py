"""The results store: one JSON RunRecord per cell, predictions beside it, every write atomic.

Layout under the store root (default ``leaderboards/results``)::

    records/<task>__<dataset>__<split>__<method>__seed<N>.json
    predictions/<same stem>.npz

A write goes to a temporary file in the same folder, is flushed and fsynced, then renamed over the target and
the folder fsynced, so a reader sees the old record or the new one, never half of one. Predictions are written
before the record that points at them; an interrupted run can leave an unreferenced predictions file, never a
record without its predictions.
"""

from __future__ import annotations

import fcntl
import io
import json
import math
import os
import re
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from bench.core import safe_io
from bench.core.errors import StoreError
from bench.core.types import CellKey, LatencyStats, MetricValue, Prediction, RunRecord, UnitScores
from bench.core.files import atomic_write_bytes
from bench.core.hashing import bytes_hash
from bench.core.paths import LEADERBOARDS

__all__ = ["Store", "DEFAULT_STORE", "SCHEMA_VERSION", "cell_stem", "stream_suffix", "latency_protocol", "record_to_json", "record_from_json", "read_record",
           "remove_stale_temporaries"]

SCHEMA_VERSION = 1
DEFAULT_STORE = LEADERBOARDS / "results"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(folder: Path) -> int:
    """Delete temporary files left by writers that no longer run; returns how many were removed."""
    removed = 0
    if not folder.is_dir():
        return 0
    for tmp in folder.glob(".*.tmp"):
        parts = tmp.name.split(".")
        pid = next((int(p) for p in reversed(parts[:-2]) if p.isdigit()), None)
        if pid is not None and not _pid_alive(pid):
            tmp.unlink(missing_ok=True)
            removed += 1
    return removed


def cell_stem(task: str, dataset: str, split: str, method: str, seed: int, *, preset: str | None = None,
              limit: int | None = None, pretrain: str | None = None) -> str:
    """The name of a cell's record (``records/<stem>.json``) and predictions: ``<task>__<dataset>__<split>__
    <method>__seed<N>``, then ``__<preset>`` for a config preset, ``__limit<N>`` for a ``--limit`` run (which so
    never replaces the full cell) and ``__pre-<dataset>[-<split>]`` for ``--pretrain-on DATASET[:SPLIT]``; a
    streaming cell's adds :func:`stream_suffix`.

    >>> cell_stem("fusion", "dlsam-sim", "dlsam-1-2", "dlsam", 0, pretrain="aistpp-sim")
    'fusion__dlsam-sim__dlsam-1-2__dlsam__seed0__pre-aistpp-sim'
    >>> cell_stem("keypoints2d", "coco", "val", "hrnet-w32", 1, preset="full", limit=5, pretrain="dance-sim:random-80-20")
    'keypoints2d__coco__val__hrnet-w32__seed1__full__limit5__pre-dance-sim-random-80-20'
    """
    stem = f"{task}__{dataset}__{split}__{method}__seed{seed}"
    if preset:
        stem += f"__{preset}"
    if limit is not None:
        stem += f"__limit{limit}"
    if pretrain:
        name, _, split_ = pretrain.partition(":")
        stem += f"__pre-{name}" + (f"-{split_}" if split_ else "")
    return stem


def stream_suffix(model: str) -> str:
    """What a streaming cell (``--stream MODEL``) adds to its offline cell's stem: ``__stream-<model>``, ``:`` as
    ``-`` (``fixed:100`` -> ``__stream-fixed-100``)."""
    return f"__stream-{model.replace(':', '-')}"


def latency_protocol(lat: LatencyStats) -> str:
    """How a record's latency was measured, in words (shown wherever its numbers are)."""
    return (f"p50 / p95 over {lat.iterations} timed calls after {lat.warmup} warm-up calls of one real-time step "
            f"(the method's latency_step: its per-frame work, no data loading), batch 1, {lat.threads} thread(s), "
            f"timed when the cell ran")


def record_to_json(record: RunRecord) -> str:
    raw = {**asdict(record), "key": record.key.as_dict()}
    for m in raw["metrics"]:                      # per-unit scores only where kept (the ranked metrics)
        if m.get("per_unit") is None:
            m.pop("per_unit", None)
    return json.dumps(raw, indent=2, sort_keys=True, allow_nan=False) + "\n"


_STORE_ERROR = safe_io.file_error(StoreError)


def _is_number(v: object, finite: bool = False) -> bool:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool)
    return ok and (not finite or math.isfinite(v))


def _validate(raw: dict, path: Path) -> None:
    """The types a record's readers rely on, so a mistyped field is one StoreError naming it."""
    def bad(where: str, expected: str, found: object) -> StoreError:
        return StoreError(f"{path}: {where}: expected {expected}, found {type(found).__name__} "
                          f"{str(found)[:60]!r}")

    for field, kind in (("key", dict), ("provenance", dict), ("predictions", dict), ("metrics", list)):
        if not isinstance(raw.get(field), kind):
            raise bad(field, "an object" if kind is dict else "a list", raw.get(field))
    for field in ("config", "complexity", "extras", "latency"):
        if raw.get(field) is not None and not isinstance(raw[field], dict):
            raise bad(field, "an object", raw[field])
    for field in ("path", "sha256"):
        if not isinstance(raw["predictions"].get(field), str):
            raise bad(f"predictions.{field}", "a string", raw["predictions"].get(field))
    for i, m in enumerate(raw["metrics"]):
        if not isinstance(m, dict):
            raise bad(f"metrics[{i}]", "an object", m)
        for field in ("name", "unit"):
            if not isinstance(m.get(field), str):
                raise bad(f"metrics[{i}].{field}", "a string", m.get(field))
        if not _is_number(m.get("value")):
            raise bad(f"metrics[{i}].value", "a number", m.get("value"))
        if not math.isfinite(m["value"]):
            raise bad(f"metrics[{i}].value", "a finite number", m["value"])
        if m.get("direction") not in ("lower", "higher"):
            raise bad(f"metrics[{i}].direction", "'lower' or 'higher'", m.get("direction"))
        for field in ("ci_low", "ci_high"):
            if m.get(field) is not None and not _is_number(m[field]):
                raise bad(f"metrics[{i}].{field}", "a number or null", m[field])
        if m.get("n") is not None and (isinstance(m["n"], bool) or not isinstance(m["n"], int)):
            raise bad(f"metrics[{i}].n", "an integer", m["n"])
        for field in ("protocol", "unit_of_analysis"):
            if m.get(field) is not None and not isinstance(m[field], str):
                raise bad(f"metrics[{i}].{field}", "a string", m[field])
        if m.get("per_unit") is not None:
            _validate_units(m["per_unit"], f"metrics[{i}].per_unit", bad)
    for field, value in (raw.get("latency") or {}).items():
        if field == "what":
            if not isinstance(value, str):
                raise bad("latency.what", "a string", value)
        elif not _is_number(value, finite=True):
            raise bad(f"latency.{field}", "a finite number", value)
    for field, value in (raw.get("complexity") or {}).items():
        if not _is_number(value, finite=True):
            raise bad(f"complexity.{field}", "a finite number", value)
    if not isinstance(raw.get("n_episodes"), int) or isinstance(raw.get("n_episodes"), bool):
        raise bad("n_episodes", "an integer", raw.get("n_episodes"))


def _validate_units(u: object, where: str, bad) -> None:
    if not isinstance(u, dict):
        raise bad(where, "an object", u)
    ids, values, draws = u.get("ids"), u.get("values"), u.get("draws")
    if not isinstance(ids, list) or not all(isinstance(x, str) for x in ids):
        raise bad(f"{where}.ids", "a list of strings", ids)
    for field, v in (("values", values), ("draws", draws)):
        if not isinstance(v, list) or not all(x is None or _is_number(x, finite=True) for x in v):
            raise bad(f"{where}.{field}", "a list of finite numbers or nulls", v)
    if len(values) != len(ids):
        raise bad(f"{where}.values", f"one value per unit ({len(ids)})", values)
    if not _is_number(u.get("resample_seed", 0)) or isinstance(u.get("resample_seed", 0), float):
        raise bad(f"{where}.resample_seed", "an integer", u.get("resample_seed"))


def record_from_json(text: str | bytes, path: Path) -> RunRecord:
    raw = safe_io.parse_json(text, path, error=_STORE_ERROR)
    if not isinstance(raw, dict):
        raise StoreError(f"{path}: expected a JSON object, found {type(raw).__name__}")
    if raw.get("schema_version") != SCHEMA_VERSION:
        raise StoreError(f"{path}: expected schema_version {SCHEMA_VERSION}, found {raw.get('schema_version')!r}")
    _validate(raw, path)
    try:
        key = CellKey.from_dict(raw["key"])
    except ValueError as exc:
        raise StoreError(f"{path}: {exc}") from None
    try:
        metrics = tuple(MetricValue(**{**m, "per_unit": UnitScores.from_dict(m["per_unit"])})
                        if m.get("per_unit") is not None else MetricValue(**m) for m in raw["metrics"])
        latency = LatencyStats(**raw["latency"]) if raw.get("latency") else None
        return RunRecord(
            schema_version=raw["schema_version"], key=key, metrics=metrics, latency=latency,
            complexity=raw.get("complexity", {}), provenance=raw["provenance"], predictions=raw["predictions"],
            config=raw.get("config", {}), synthetic=bool(raw["synthetic"]), n_episodes=int(raw["n_episodes"]),
            extras=raw.get("extras", {}),
        )
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise StoreError(f"{path}: record is missing or has a malformed field ({str(exc)[:200]})") from None


def _text(path: Path) -> str:
    return safe_io.read_text(path, kind="json", error=_STORE_ERROR)


def read_record(path: Path) -> RunRecord:
    """The run record at ``path`` (a regular file within the JSON size limit; StoreError naming it if not)."""
    return record_from_json(_text(Path(path)), Path(path))


def _npz_bytes(predictions: Iterable[Prediction]) -> bytes:
    arrays: dict[str, np.ndarray] = {}
    labels: dict[str, str] = {}
    for i, p in enumerate(predictions):
        arrays[f"{i}/episode_id"] = np.asarray(p.episode_id)
        for name, arr in p.arrays().items():
            arrays[f"{i}/{name}"] = arr
        if p.label is not None:
            labels[p.episode_id] = p.label
    arrays["labels_json"] = np.asarray(json.dumps(labels, sort_keys=True))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


class Store:
    """A folder of run records. ``Store(path)`` creates nothing until the first write."""

    def __init__(self, root: str | os.PathLike[str] | None = None):
        self.root = Path(root) if root is not None else DEFAULT_STORE
        # path -> ((inode, size, mtime), record): each record file is parsed once while it is unchanged, however
        # many views (tables, plots, the page) one command builds from the store
        self._parsed: dict[Path, tuple[tuple[int, int, int], RunRecord]] = {}

    @property
    def records_dir(self) -> Path:
        return self.root / "records"

    def record_path(self, stem: str) -> Path:
        return self.records_dir / f"{stem}.json"

    def predictions_path(self, stem: str, sha256: str | None = None) -> Path:
        """``predictions/<stem>.<first 12 hex of the hash>.npz``: a new run's predictions never overwrite the
        file the stored record points at, so a record and its predictions change together or not at all."""
        return self.root / "predictions" / (f"{stem}.npz" if sha256 is None else f"{stem}.{sha256[:12]}.npz")

    def _check_root(self) -> None:
        if self.root.exists() and not self.root.is_dir():
            raise StoreError(f"{self.root}: the store must be a folder, found a file (--store DIR)")

    def _write(self, path: Path, data: bytes) -> None:
        self._check_root()
        try:
            atomic_write_bytes(path, data)
        except OSError as exc:      # disk full, read-only, permissions: the previous file is left as it was
            raise StoreError(f"{path}: cannot write ({exc.strerror or exc}); the store keeps its previous "
                             "record") from None

    @contextmanager
    def lock(self, stem: str) -> Iterator[None]:
        """An exclusive lock on one cell across processes (POSIX advisory lock on ``locks/<stem>.lock``).

        It also clears temporaries orphaned by killed writers, which only a lock holder may safely do.
        """
        self._check_root()
        lock_dir = self.root / "locks"
        try:
            lock_dir.mkdir(parents=True, exist_ok=True)
            fh = open(lock_dir / f"{stem}.lock", "a+")
        except OSError as exc:
            raise StoreError(f"{lock_dir}: cannot take the cell lock ({exc.strerror or exc}); the store must be a "
                             "writable folder") from None
        with fh:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            try:
                remove_stale_temporaries(self.records_dir)
                remove_stale_temporaries(self.root / "predictions")
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

    def get(self, stem: str) -> RunRecord | None:
        path = self.record_path(stem)
        if not path.is_file():
            return None
        return self._read(path)

    def matches(self, stem: str, key: CellKey) -> bool:
        """True when the stored record for ``stem`` has exactly this key (so the cell need not run again)."""
        try:
            rec = self.get(stem)
        except StoreError:
            return False  # unreadable: run again and replace it
        return rec is not None and rec.key == key

    def write_predictions(self, stem: str, predictions: Iterable[Prediction]) -> dict[str, str]:
        """Write a run's predictions beside (never over) the stored record's; ``{"path", "sha256"}``."""
        data = _npz_bytes(predictions)
        sha = bytes_hash(data, n=None)
        path = self.predictions_path(stem, sha)
        self._write(path, data)
        return {"path": str(path.relative_to(self.root)), "sha256": sha}

    def write_predictions_bytes(self, stem: str, data: bytes) -> dict[str, str]:
        """:meth:`write_predictions` for predictions already serialised (a remote worker's npz bytes)."""
        sha = bytes_hash(data, n=None)
        path = self.predictions_path(stem, sha)
        self._write(path, data)
        return {"path": str(path.relative_to(self.root)), "sha256": sha}

    def write_record(self, stem: str, record: RunRecord) -> Path:
        """Replace the record of ``stem`` atomically, then remove the predictions files it no longer points at."""
        path = self.record_path(stem)
        self._write(path, record_to_json(record).encode())
        keep = self.root / record.predictions["path"]
        for old in (self.root / "predictions").glob(f"{stem}*.npz"):
            tag = old.name[len(stem):-len(".npz")]     # "" (a store written before hashed names) or ".<hash12>"
            if old != keep and (tag == "" or re.fullmatch(r"\.[0-9a-f]{12}", tag)):
                old.unlink(missing_ok=True)
        return path

    def load_predictions(self, record: RunRecord) -> list[Prediction]:
        """The stored predictions of ``record``, checked against the hash the record holds."""
        path = self.root / record.predictions["path"]
        data = safe_io.read_bytes(path, kind="npz", error=_STORE_ERROR)
        if bytes_hash(data, n=None) != record.predictions["sha256"]:
            raise StoreError(f"{path}: predictions do not match the hash in their record")
        z = safe_io.npz_from_bytes(data, path, error=_STORE_ERROR)   # the hash matched: corrupt only if written so
        labels = safe_io.parse_json(str(z.get("labels_json", "{}")), path, error=_STORE_ERROR)
        groups: dict[int, dict[str, np.ndarray]] = {}
        try:
            for name in z:
                if "/" in name:
                    i, field = name.split("/", 1)
                    groups.setdefault(int(i), {})[field] = z[name]
        except ValueError:
            raise StoreError(f"{path}: unexpected array name {name!r} in stored predictions") from None
        out = []
        for i in sorted(groups):
            g = groups[i]
            eid = str(g.pop("episode_id"))
            out.append(Prediction(episode_id=eid, label=labels.get(eid), **g))
        return out

    def records(self) -> list[tuple[Path, RunRecord]]:
        """Every record, sorted by file name (deterministic)."""
        if not self.records_dir.is_dir():
            return []
        return [(p, self._read(p)) for p in sorted(self.records_dir.glob("*.json"))]

    def _read(self, path: Path) -> RunRecord:
        try:
            st = path.stat()
        except OSError:
            return read_record(path)                       # gone or unreadable: the reader's own error
        key = (st.st_ino, st.st_size, st.st_mtime_ns)      # an atomic replace gives a new inode
        hit = self._parsed.get(path)
        if hit is not None and hit[0] == key:
            return hit[1]
        rec = read_record(path)
        self._parsed[path] = (key, rec)
        return rec

    def frame(self):
        """The store as a pandas DataFrame: one row per (cell, metric)."""
        import pandas as pd

        rows = []
        for path, rec in self.records():
            k = rec.key
            for m in rec.metrics:
                rows.append({
                    "record": str(path.relative_to(self.root)), "task": k.task, "dataset": k.dataset,
                    "dataset_revision": k.dataset_revision, "split": k.split, "method": k.method,
                    "method_version": k.method_version, "seed": k.seed, "synthetic": rec.synthetic,
                    "metric": m.name, "value": m.value, "ci_low": m.ci_low, "ci_high": m.ci_high, "n": m.n,
                    "direction": m.direction, "unit": m.unit,
                    "latency_p50_ms": rec.latency.p50_ms if rec.latency else None,
                    "latency_p95_ms": rec.latency.p95_ms if rec.latency else None,
                    "latency_protocol": latency_protocol(rec.latency) if rec.latency else "",
                    "params": rec.complexity.get("params"), "flops": rec.complexity.get("flops"),
                    "preset": k.preset or "", "pretrain": k.pretrain.dataset if k.pretrain else "",
                    "pretrain_synthetic": bool(k.pretrain and k.pretrain.synthetic), "stream": k.stream or "",
                })
        columns = ["record", "task", "dataset", "dataset_revision", "split", "method", "method_version", "seed",
                   "synthetic", "metric", "value", "ci_low", "ci_high", "n", "direction", "unit",
                   "latency_p50_ms", "latency_p95_ms", "latency_protocol", "params", "flops", "preset", "pretrain",
                   "pretrain_synthetic", "stream"]
        return pd.DataFrame(rows, columns=columns)
