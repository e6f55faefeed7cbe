"""The expected revision of every registered simulated set: ``datasets/synthetic/revisions.json``.

The simulator writes canonical bytes (see :mod:`bench.sim.synth`), so a registered set has one
revision on every machine. The manifest holds it, with the parameters and simulator version it was made from;
``bench data verify [NAME ...]`` regenerates (or reads the cached copy of) each set and compares, and a test
regenerates every set under lowered SIMD dispatch and requires the manifest's revisions.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from bench.core.errors import ConfigError
from bench.core.paths import REPO_ROOT

__all__ = ["MANIFEST", "Check", "expected_revisions", "verify", "update_manifest"]

MANIFEST = REPO_ROOT / "datasets" / "synthetic" / "revisions.json"


@dataclass(frozen=True, slots=True)
class Check:
    name: str
    expected: str | None          # None: the manifest has no entry for this set
    revision: str
    root: str

    @property
    def ok(self) -> bool:
        return self.expected == self.revision


def _read(path: Path) -> dict:
    from bench.core import safe_io

    if not path.exists():
        raise ConfigError(f"{path}: no manifest; create it with `bench data verify --update`")
    raw = safe_io.read_json(path, error=safe_io.file_error(ConfigError))
    sets = raw.get("sets") if isinstance(raw, dict) else None
    if not isinstance(sets, dict) or not all(isinstance(v, dict) and isinstance(v.get("revision"), str)
                                             for v in sets.values()):
        raise ConfigError(f"{path}: expected {{'sets': {{NAME: {{'revision': HEX, ...}}}}}}")
    return raw


def expected_revisions(path: Path = MANIFEST) -> dict[str, str]:
    """``{set name: revision}`` from the manifest."""
    return {name: entry["revision"] for name, entry in _read(path)["sets"].items()}


def _names(names: Sequence[str] | None) -> list[str]:
    from bench.sim.synth import SIM_DATASETS

    if not names:
        return list(SIM_DATASETS)
    unknown = [n for n in names if n not in SIM_DATASETS]
    if unknown:
        raise ConfigError(f"not a registered simulated set: {', '.join(unknown)}; expected some of "
                          f"{', '.join(SIM_DATASETS)}")
    return list(names)


def _revision(name: str, root: str | Path | None) -> tuple[str, str]:
    from bench.datasets.registry import datasets

    ds = datasets.get(name)(root=root)
    return ds.revision, str(ds.root)


def verify(names: Sequence[str] | None = None, *, root: str | Path | None = None,
           path: Path = MANIFEST) -> list[Check]:
    """Each set's revision (generated under ``$BENCH_CACHE`` on first use, or read at ``root``) beside the
    manifest's."""
    names = _names(names)
    if root is not None and len(names) != 1:
        raise ConfigError("--root names one folder: give exactly one set name with it")
    want = expected_revisions(path)
    out = []
    for name in names:
        rev, where = _revision(name, root)
        out.append(Check(name, want.get(name), rev, where))
    return out


def update_manifest(path: Path = MANIFEST) -> dict[str, str]:
    """Regenerate every registered set and write its revision, parameters and simulator version."""
    import numpy as np

    from bench.sim.synth import SIM_DATASETS, synth_version
    from bench.core.files import atomic_write_bytes

    sets = {}
    for name, (source, params) in SIM_DATASETS.items():
        rev, _ = _revision(name, None)
        sets[name] = {"revision": rev, "simulator": source, "params": params, "synth_version": synth_version(source)}
    doc = {"note": "expected revision of each registered simulated set on every machine; "
                   "`bench data verify` checks, `bench data verify --update` rewrites",
           "made_with": {"numpy": np.__version__, "opencv-python-headless": _opencv_version()}, "sets": sets}
    atomic_write_bytes(path, (json.dumps(doc, indent=2, sort_keys=True) + "\n").encode())
    return {k: v["revision"] for k, v in sets.items()}


def _opencv_version() -> str:
    try:
        import cv2
    except ImportError:
        return "not installed"
    return str(cv2.__version__)
