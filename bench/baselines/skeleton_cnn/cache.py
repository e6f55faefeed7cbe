"""Checkpoint cache of the learned action methods: a second run on the same data, config and seed loads.

Key: (method name, config hash (which includes the method version), fingerprint of the training episodes,
seed). Files live under ``$BENCH_CACHE/checkpoints`` or ``~/.cache/hri-bench/checkpoints`` and are written atomically by
the method (:func:`bench.results.atomic_write_bytes`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Sequence

import numpy as np

from bench.baselines.common import checkpoint_dir
from bench.types import Episode

__all__ = ["cache_dir", "checkpoint_path", "training_fingerprint"]


cache_dir = checkpoint_dir


def training_fingerprint(episodes: Sequence[Episode], label: str) -> str:
    """16 hex digits over each episode's dataset, id, subject, label, layout and joints3d bytes, in order."""
    h = hashlib.sha256()
    for ep in episodes:
        h.update(f"{ep.dataset}\0{ep.id}\0{ep.subject}\0{ep.labels.get(label, '')}\0{ep.skeleton.name}\0"
                 f"{ep.fps}\0".encode())
        if ep.joints3d is not None:
            arr = np.ascontiguousarray(ep.joints3d, dtype=np.float64)
            h.update(str(arr.shape).encode())
            h.update(arr.tobytes())
    return h.hexdigest()[:16]


def checkpoint_path(method: str, config_hash: str, fingerprint: str, seed: int) -> Path:
    return cache_dir() / f"{method}-{config_hash}-{fingerprint}-s{seed}.pt"
