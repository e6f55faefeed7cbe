"""The model zoo: a method trained once (``bench train``, :mod:`bench.run.train`), its checkpoint published with
its card, cells loading it.

A zoo entry is four files under ``models/zoo/`` named ``<method>__<dataset>__<preset>__seed<N>``:

- ``.pt``         the method's checkpoint (what ``Method.checkpoint_bytes`` writes);
- ``.card.json``  its card: method and version, the config and its hash, the dataset, its revision, the split and
  the side trained on, seed, steps, batch size, wall time, device, machine, git revision, the checkpoint's
  sha256 and size;
- ``.curve.csv``  the training curve (step, loss, learning rate, wall seconds), drawn as ``.curve.png``.

``bench run METHOD DATASET --preset zoo`` loads the checkpoint instead of training: its config comes from the
card, its sha256 enters the cell key, and a missing, altered or mismatched checkpoint is a one-line error.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from bench.core import safe_io
from bench.core.errors import ConfigError
from bench.core.paths import REPO_ROOT
from bench.methods.base import Method, config_from_dict

__all__ = ["ZOO_DIR", "ZOO_PRESET", "zoo_root", "ZooEntry", "zoo_stem", "find", "config_of", "entries", "sha256_file"]

ZOO_DIR = REPO_ROOT / "models" / "zoo"    # the published zoo ($BENCH_ZOO points elsewhere, e.g. in tests)
ZOO_PRESET = "zoo"                      # the preset name under which cells load a zoo checkpoint


def zoo_root(zoo_dir: Path | str | None = None) -> Path:
    """``zoo_dir`` if given, else ``$BENCH_ZOO``, else the committed ``models/zoo``."""
    return Path(zoo_dir or os.environ.get("BENCH_ZOO") or ZOO_DIR)


def zoo_stem(method: str, dataset: str, preset: str, seed: int) -> str:
    return f"{method}__{dataset}__{preset}__seed{seed}"


@dataclass(frozen=True, slots=True)
class ZooEntry:
    """A published checkpoint, checked against its card."""

    checkpoint: Path
    card: dict[str, Any]

    @property
    def sha256(self) -> str:
        return str(self.card["sha256"])


_ERR = safe_io.file_error(ConfigError)


# ----------------------------------------------------------------------------------------------------- loading
def _read_card(path: Path) -> dict[str, Any]:
    card = safe_io.read_json(path, error=_ERR)
    need = {"method": str, "method_version": str, "config": dict, "config_hash": str, "dataset": str,
            "dataset_revision": str, "split": str, "seed": int, "steps": int, "sha256": str}
    if not isinstance(card, dict):
        raise ConfigError(f"{path}: expected a zoo card (a JSON object), found {type(card).__name__}")
    for key, kind in need.items():
        if not isinstance(card.get(key), kind) or isinstance(card.get(key), bool):
            raise ConfigError(f"{path}: key {key!r}: expected {kind.__name__}, found {card.get(key)!r:.60}")
    return card


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    safe_io.update_hash(h, path, error=_ERR)
    return h.hexdigest()


class ZooMissing(ConfigError):
    """The zoo holds no checkpoint for the cell (a grid leaves such a cell out and says so; a single run fails)."""


def find(method_cls: type[Method], dataset: str, revision: str, split: str, seed: int,
         preset: str = ZOO_PRESET, zoo_dir: Path | None = None) -> ZooEntry:
    """The zoo checkpoint of ``method_cls`` trained on ``dataset`` (at ``revision``, training side of ``split``)
    with ``seed``; a ConfigError says what is missing, altered or trained on something else."""
    zoo_dir = zoo_root(zoo_dir)
    stem = zoo_stem(method_cls.name, dataset, preset, seed)
    ckpt, card_path = zoo_dir / f"{stem}.pt", zoo_dir / f"{stem}.card.json"
    if not card_path.exists() or not ckpt.exists():
        missing = card_path if not card_path.exists() else ckpt
        raise ZooMissing(f"no zoo checkpoint for {method_cls.name} on {dataset} (seed {seed}): {missing} does not "
                          f"exist; train it with `bench train {method_cls.name} {dataset} --split {split} "
                          f"--preset {preset} --seed {seed}`")
    card = _read_card(card_path)
    wanted = {"method": method_cls.name, "method_version": method_cls.version, "dataset": dataset,
              "dataset_revision": revision, "split": split, "seed": seed}
    for key, value in wanted.items():
        if card[key] != value:
            raise ConfigError(f"{card_path}: key {key!r}: the checkpoint was trained with {card[key]!r}, the cell "
                              f"needs {value!r}; retrain it with `bench train {method_cls.name} {dataset} --split "
                              f"{split} --preset {preset} --seed {seed}`")
    digest = sha256_file(ckpt)
    if digest != card["sha256"]:
        raise ConfigError(f"{ckpt}: sha256 {digest[:16]}... differs from its card's {card['sha256'][:16]}...; the "
                          f"checkpoint was altered or replaced without its card")
    return ZooEntry(ckpt, card)


def config_of(method_cls: type[Method], entry: ZooEntry) -> Any:
    """The config the checkpoint was trained with (what the cell's key and record name)."""
    raw = dict(entry.card["config"])
    for f in fields(method_cls.Config):          # JSON gives lists where configs hold tuples
        if isinstance(raw.get(f.name), list):
            raw[f.name] = tuple(raw[f.name])
    return config_from_dict(method_cls.Config, raw)


def entries(zoo_dir: Path | None = None) -> list[dict[str, Any]]:
    """Every card in the zoo folder (unchecked; ``find`` checks one before use), sorted by file name."""
    zoo_dir = zoo_root(zoo_dir)
    return [_read_card(p) for p in sorted(zoo_dir.glob("*.card.json"))] if zoo_dir.is_dir() else []
