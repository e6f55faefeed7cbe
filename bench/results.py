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
import hashlib
import io
import json
import os
import tempfile
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Iterable, Iterator, Mapping

import numpy as np

from bench.errors import StoreError
from bench.types import LatencyStats, MetricValue, Prediction, RunRecord

__all__ = ["Store", "DEFAULT_STORE", "SCHEMA_VERSION", "cell_stem", "record_to_json", "record_from_json",
           "atomic_write_bytes", "remove_stale_temporaries"]

SCHEMA_VERSION = 1
DEFAULT_STORE = Path(__file__).resolve().parents[1] / "leaderboards" / "results"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers never see a partial file.

    The temporary file's name carries the writer's pid, so a writer killed mid-write leaves a file that
    :func:`remove_stale_temporaries` can recognise as orphaned.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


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


def cell_stem(task: str, dataset: str, split: str, method: str, seed: int) -> str:
    return f"{task}__{dataset}__{split}__{method}__seed{seed}"


def record_to_json(record: RunRecord) -> str:
    return json.dumps(asdict(record), indent=2, sort_keys=True, allow_nan=False) + "\n"


def record_from_json(text: str, path: Path) -> RunRecord:
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise StoreError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg})") from None
    if not isinstance(raw, dict):
        raise StoreError(f"{path}: expected a JSON object, found {type(raw).__name__}")
    if raw.get("schema_version") != SCHEMA_VERSION:
        raise StoreError(f"{path}: expected schema_version {SCHEMA_VERSION}, found {raw.get('schema_version')!r}")
    try:
        metrics = tuple(MetricValue(**m) for m in raw["metrics"])
        latency = LatencyStats(**raw["latency"]) if raw.get("latency") else None
        return RunRecord(
            schema_version=raw["schema_version"], key=raw["key"], metrics=metrics, latency=latency,
            complexity=raw.get("complexity", {}), provenance=raw["provenance"], predictions=raw["predictions"],
            config=raw.get("config", {}), synthetic=bool(raw["synthetic"]), n_episodes=int(raw["n_episodes"]),
            extras=raw.get("extras", {}),
        )
    except (KeyError, TypeError) as exc:
        raise StoreError(f"{path}: record is missing or has a malformed field ({exc})") from None


def _text(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StoreError(f"{path}: run record is not UTF-8 text (byte {exc.start})") from None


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

    @property
    def records_dir(self) -> Path:
        return self.root / "records"

    def record_path(self, stem: str) -> Path:
        return self.records_dir / f"{stem}.json"

    def predictions_path(self, stem: str) -> Path:
        return self.root / "predictions" / f"{stem}.npz"

    @contextmanager
    def lock(self, stem: str) -> Iterator[None]:
        """An exclusive lock on one cell across processes (POSIX advisory lock on ``locks/<stem>.lock``).

        It also clears temporaries orphaned by killed writers, which only a lock holder may safely do.
        """
        lock_dir = self.root / "locks"
        lock_dir.mkdir(parents=True, exist_ok=True)
        with open(lock_dir / f"{stem}.lock", "a+") as fh:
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
        return record_from_json(_text(path), path)

    def matches(self, stem: str, key: Mapping[str, object]) -> bool:
        """True when the stored record for ``stem`` has exactly this key (so the cell need not run again)."""
        try:
            rec = self.get(stem)
        except StoreError:
            return False  # unreadable: run again and replace it
        return rec is not None and dict(rec.key) == dict(key)

    def write_predictions(self, stem: str, predictions: Iterable[Prediction]) -> dict[str, str]:
        data = _npz_bytes(predictions)
        path = self.predictions_path(stem)
        atomic_write_bytes(path, data)
        return {"path": str(path.relative_to(self.root)), "sha256": hashlib.sha256(data).hexdigest()}

    def write_record(self, stem: str, record: RunRecord) -> Path:
        path = self.record_path(stem)
        atomic_write_bytes(path, record_to_json(record).encode())
        return path

    def load_predictions(self, record: RunRecord) -> list[Prediction]:
        """The stored predictions of ``record``, checked against the hash the record holds."""
        path = self.root / record.predictions["path"]
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise StoreError(f"{path}: cannot read predictions ({exc.strerror})") from None
        if hashlib.sha256(data).hexdigest() != record.predictions["sha256"]:
            raise StoreError(f"{path}: predictions do not match the hash in their record")
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            labels = json.loads(str(z["labels_json"]))
            groups: dict[int, dict[str, np.ndarray]] = {}
            for name in z.files:
                if "/" in name:
                    i, field = name.split("/", 1)
                    groups.setdefault(int(i), {})[field] = z[name]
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
        return [(p, record_from_json(_text(p), p)) for p in sorted(self.records_dir.glob("*.json"))]

    def frame(self):
        """The store as a pandas DataFrame: one row per (cell, metric)."""
        import pandas as pd

        rows = []
        for path, rec in self.records():
            k = rec.key
            for m in rec.metrics:
                rows.append({
                    "record": str(path.relative_to(self.root)), "task": k["task"], "dataset": k["dataset"],
                    "dataset_revision": k["dataset_revision"], "split": k["split"], "method": k["method"],
                    "method_version": k["method_version"], "seed": k["seed"], "synthetic": rec.synthetic,
                    "metric": m.name, "value": m.value, "ci_low": m.ci_low, "ci_high": m.ci_high, "n": m.n,
                    "direction": m.direction, "unit": m.unit,
                    "latency_p50_ms": rec.latency.p50_ms if rec.latency else None,
                    "latency_p95_ms": rec.latency.p95_ms if rec.latency else None,
                    "params": rec.complexity.get("params"), "flops": rec.complexity.get("flops"),
                    "preset": k.get("preset") or "", "pretrain": (k.get("pretrain") or {}).get("dataset", ""),
                    "pretrain_synthetic": bool((k.get("pretrain") or {}).get("synthetic", False)),
                })
        columns = ["record", "task", "dataset", "dataset_revision", "split", "method", "method_version", "seed",
                   "synthetic", "metric", "value", "ci_low", "ci_high", "n", "direction", "unit",
                   "latency_p50_ms", "latency_p95_ms", "params", "flops", "preset", "pretrain",
                   "pretrain_synthetic"]
        return pd.DataFrame(rows, columns=columns)
