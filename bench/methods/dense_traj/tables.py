"""Paper 002's Table 2 / Table 4 in ``RunRecord.extras``-ready form (plain JSON-serialisable dicts).

Protocol (section 4): leave-one-subject-out, accuracy per held-out subject ("patient"), "avg." the mean over
subjects. Features are cached per video, so the rows of one encoding reuse the same trajectories.

>>> per_subject_accuracy(episodes, DenseTrajConfig(encoding="bovw", descriptors=("mbh",)))  # doctest: +SKIP
{'s01': 0.5, 's02': 0.75, ...}
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from bench.methods.dense_traj.method import DenseTrajConfig, DenseTrajectories
from bench.core.types import Episode

__all__ = ["per_subject_accuracy", "table2", "table4", "TABLE2_ROWS"]

TABLE2_ROWS = {"traject.": ("traj",), "HOG": ("hog",), "HOF": ("hof",), "MBH": ("mbh",),
               "combined": ("traj", "hog", "hof", "mbh")}


def per_subject_accuracy(episodes: Sequence[Episode], config: DenseTrajConfig, *, seed: int = 0) -> dict[str, float]:
    """{subject: accuracy} of leave-one-subject-out runs of the dense-trajectory classifier under ``config``."""
    subjects = sorted({ep.subject for ep in episodes})
    out: dict[str, float] = {}
    for s in subjects:
        train = [ep for ep in episodes if ep.subject != s]
        test = [ep for ep in episodes if ep.subject == s]
        model = DenseTrajectories(config, seed=seed)
        model.fit(train, "action")
        preds = model.predict(test)
        out[s] = float(np.mean([p.label == ep.labels["action"] for p, ep in zip(preds, test)]))
    return out


def table2(episodes: Sequence[Episode], base: DenseTrajConfig = DenseTrajConfig(), *, seed: int = 0,
           encodings: Sequence[str] = ("bovw", "vlad", "fisher")) -> dict[str, dict[str, dict[str, float]]]:
    """Table 2: ``{encoding: {row: {subject: accuracy, ..., "avg.": mean}}}`` for the rows of :data:`TABLE2_ROWS`."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for enc in encodings:
        out[enc] = {}
        for row, descs in TABLE2_ROWS.items():
            acc = per_subject_accuracy(episodes, replace(base, encoding=enc, descriptors=descs), seed=seed)
            out[enc][row] = {**acc, "avg.": float(np.mean(list(acc.values())))}
    return out


def table4(episodes: Sequence[Episode], base: DenseTrajConfig = DenseTrajConfig(), *,
           seed: int = 0) -> dict[str, dict[str, float]]:
    """Table 4: per row, mean LOSO accuracy without ("GR") and with ("SS+GR") the box filter, BoVW, and the
    relative improvement in percent."""
    out = {}
    for row, descs in TABLE2_ROWS.items():
        cfg = replace(base, encoding="bovw", descriptors=descs)
        a = float(np.mean(list(per_subject_accuracy(episodes, replace(cfg, bbox_filter=False), seed=seed).values())))
        b = float(np.mean(list(per_subject_accuracy(episodes, replace(cfg, bbox_filter=True), seed=seed).values())))
        out[row] = {"GR": a, "SS+GR": b, "impr_percent": 100.0 * (b - a) / a if a > 0 else float("nan")}
    return out
