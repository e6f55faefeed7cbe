"""The action task (papers 002 and 003): one class label per skeleton sequence or video clip.

Scored with accuracy, mean class accuracy (MMAction2: a class without test samples counts 0) and macro-F1,
each with a seeded bootstrap 95% CI over subjects (the unit a subject-wise protocol resamples; over episodes
when there is a single subject). The record's extras hold the confusion matrix and per-subject accuracy.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from bench.core.errors import ConfigError, MethodError
from bench.core.hashing import bytes_hash, stable_hash
from bench.metrics.bootstrap import bootstrap_ci, bootstrap_units
from bench.metrics.classification import accuracy, confusion_matrix, macro_f1, mean_class_accuracy, per_subject_accuracy
from bench.tasks import TASKS
from bench.tasks.base import TaskBase
from bench.core.types import Episode, MetricValue, Prediction

__all__ = ["ActionTask"]

LABEL = "action"


class ActionTask(TaskBase):
    spec = TASKS["action"]
    bootstrap_resamples = 1000
    early = True                  # the first part of a sequence is a sequence: early recognition

    def protocol_hash(self) -> str:
        # in insertion order, unlike the other tasks' (the committed records carry this hash)
        return stable_hash({"task": "action", "v": 1, "label": LABEL, "resamples": self.bootstrap_resamples},
                           sort_keys=False, default=None)

    def inputs_hash(self) -> str:
        return bytes_hash(b"action-inputs-v1")

    def prepare(self, episodes: Sequence[Episode], seed: int) -> list[Episode]:
        """Episodes as they are; each must carry labels['action']."""
        for ep in episodes:
            if LABEL not in ep.labels:
                raise ConfigError(f"episode {ep.id!r} of {ep.dataset!r} has no {LABEL!r} label "
                                  f"(labels: {', '.join(ep.labels) or 'none'})")
        return list(episodes)

    def _pairs(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]):
        by_id = {p.episode_id: p for p in predictions}
        y, p, subjects = [], [], []
        for ep in episodes:
            pred = by_id.get(ep.id)
            if pred is None or pred.label is None:
                raise MethodError(f"no label predicted for episode {ep.id!r}")
            y.append(ep.labels[LABEL])
            p.append(pred.label)
            subjects.append(ep.subject or ep.id)
        return np.asarray(p, dtype=object), np.asarray(y, dtype=object), np.asarray(subjects, dtype=object)

    @staticmethod
    def classes(episodes: Sequence[Episode]) -> list[str]:
        return sorted({ep.labels[LABEL] for ep in episodes})

    def score(self, episodes: Sequence[Episode], predictions: Sequence[Prediction], seed: int) -> list[MetricValue]:
        p, y, subjects = self._pairs(episodes, predictions)
        labels = self.classes(episodes)
        groups = sorted(set(subjects.tolist()))
        unit = "subject" if len(groups) > 1 else "episode"
        members = ([np.flatnonzero(subjects == g) for g in groups] if unit == "subject"
                   else [np.array([i]) for i in range(len(y))])
        fns = {"accuracy": lambda a, b: accuracy(a, b),
               "mean_class_accuracy": lambda a, b: mean_class_accuracy(a, b, labels=labels),
               "macro_f1": lambda a, b: macro_f1(a, b, labels=labels)}
        out = []
        for spec in self.spec.metrics:
            fn = fns[spec.name]

            def stat(idx: np.ndarray, fn=fn) -> float:
                rows = np.concatenate([members[i] for i in idx])
                return fn(p[rows], y[rows])

            per_unit = None
            if spec.name == self.spec.primary:   # the ranked metric keeps its per-unit scores for paired tests
                ids = groups if unit == "subject" else [ep.id for ep in episodes]
                lo, hi, per_unit = bootstrap_units(ids, stat, seed=seed, resamples=self.bootstrap_resamples)
            else:
                lo, hi = bootstrap_ci(len(members), stat, seed=seed, resamples=self.bootstrap_resamples)
            out.append(MetricValue(spec.name, float(fn(p, y)), spec.direction, spec.unit, n=len(members),
                                   ci_low=lo, ci_high=hi, unit_of_analysis=unit,
                                   protocol=f"{spec.description}; {len(y)} test episodes, {len(labels)} classes",
                                   per_unit=per_unit))
        return out

    def extras(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> dict[str, object]:
        p, y, subjects = self._pairs(episodes, predictions)
        labels = self.classes(episodes)
        extra_pred = sorted(set(p.tolist()) - set(labels))   # predicted classes that never occur in the test set
        cm = confusion_matrix(p, y, labels + extra_pred)
        return {"labels": labels + extra_pred, "confusion_matrix": cm.astype(int).tolist(),
                "per_subject_accuracy": per_subject_accuracy(p, y, subjects)}
