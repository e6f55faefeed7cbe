"""The training fingerprint of the learned action methods' checkpoint cache.

Key: (method name, config hash (which includes the method version), this fingerprint of the training
episodes, seed); the file name, folder and load-or-train step are :mod:`bench.core.cache`'s. The fingerprint is
the method's own: it covers what skeleton-cnn learns from (labels, subjects, layout, frame rate, joints3d).
"""

from __future__ import annotations

import hashlib
from typing import Sequence

import numpy as np

from bench.core.types import Episode

__all__ = ["training_fingerprint"]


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
