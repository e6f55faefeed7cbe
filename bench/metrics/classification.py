"""Action / gesture classification metrics, after MMAction2 ``evaluation/functional/accuracy.py`` (metrics.md b.7).

``N`` samples (clips, segments), ``C`` classes. Labels are any hashable values of one kind (ints or strings);
values are fractions in [0, 1] as MMAction2 returns them (multiply by 100 for tables in percent).

Missing predictions: a label of ``None`` or a NaN score raises :class:`MetricError`; a method that abstains must
predict an explicit "no activity" class, so that the abstention is counted as an error in every metric alike.
"""

from __future__ import annotations

from typing import Literal, Sequence

import numpy as np

from bench.core.errors import MetricError
from bench.core.arrays import as_float_array
from bench.metrics.base import Metric

__all__ = [
    "accuracy",
    "per_subject_accuracy",
    "confusion_matrix",
    "mean_class_accuracy",
    "macro_f1",
    "top_k_accuracy",
    "top5_accuracy",
    "ACCURACY",
    "MEAN_CLASS_ACCURACY",
    "MACRO_F1",
    "TOP5_ACCURACY",
]


def _labels(x: object, name: str) -> np.ndarray:
    arr = np.asarray(x)
    if arr.ndim != 1:
        raise MetricError(f"{name}: expected a 1-D array of labels (N,), got shape {arr.shape}")
    if arr.dtype == object and any(v is None for v in arr):
        raise MetricError(f"{name}: contains None labels; predict an explicit class instead")
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        raise MetricError(f"{name}: contains {int((~np.isfinite(arr)).sum())} non-finite labels")
    return arr


def _pair(pred: object, target: object) -> tuple[np.ndarray, np.ndarray]:
    p = _labels(pred, "pred")
    t = _labels(target, "target")
    if p.shape != t.shape:
        raise MetricError(f"expected predicted and target labels of the same shape (N,), got {p.shape} and {t.shape}")
    if t.shape[0] == 0:
        raise MetricError("expected at least one sample, got 0")
    return p, t


def _label_order(p: np.ndarray, t: np.ndarray, labels: Sequence[object] | None) -> list[object]:
    if labels is None:
        # MMAction2's confusion_matrix: the sorted union of predicted and true labels.
        try:
            return sorted(set(p.tolist()) | set(t.tolist()))
        except TypeError:
            raise MetricError("labels of mixed types cannot be ordered; pass labels= explicitly") from None
    order = list(labels)
    if len(set(order)) != len(order):
        raise MetricError(f"labels must be unique, got {order}")
    return order


def accuracy(pred: Sequence[object], target: Sequence[object]) -> float:
    """Fraction of samples whose predicted label equals the target.

    >>> accuracy(["wave", "sit", "sit"], ["wave", "sit", "walk"])
    0.6666666666666666
    """
    p, t = _pair(pred, target)
    return float((p == t).mean())


def per_subject_accuracy(pred: Sequence[object], target: Sequence[object],
                         subjects: Sequence[object]) -> dict[str, float]:
    """Accuracy per subject (paper 002's per-patient accuracy), keys stringified and sorted.

    >>> per_subject_accuracy([1, 2, 2, 2], [1, 2, 1, 1], ["s1", "s1", "s2", "s2"])
    {'s1': 1.0, 's2': 0.0}
    """
    p, t = _pair(pred, target)
    s = np.asarray([str(x) for x in np.asarray(subjects, dtype=object).ravel()])
    if np.asarray(subjects, dtype=object).shape != t.shape:
        raise MetricError(f"expected one subject per sample, shape {t.shape}, got {np.asarray(subjects).shape}")
    uniq, inv = np.unique(s, return_inverse=True)
    hits = np.bincount(inv, weights=(p == t).astype(float), minlength=len(uniq))
    counts = np.bincount(inv, minlength=len(uniq))
    return {str(u): float(h / c) for u, h, c in zip(uniq, hits, counts)}


def confusion_matrix(pred: Sequence[object], target: Sequence[object], labels: Sequence[object]) -> np.ndarray:
    """Counts ``(C, C)`` int: row = true label, column = predicted label, in the order of ``labels``.

    ``labels`` is required so that the layout is stable across splits; a label outside it raises.

    >>> confusion_matrix(["a", "b", "b"], ["a", "a", "b"], labels=["a", "b"]).tolist()
    [[1, 1], [0, 1]]
    """
    p, t = _pair(pred, target)
    order = _label_order(p, t, labels)
    index = {lab: i for i, lab in enumerate(order)}
    try:
        ti = np.array([index[v] for v in t.tolist()], dtype=np.int64)
        pi = np.array([index[v] for v in p.tolist()], dtype=np.int64)
    except KeyError as exc:
        raise MetricError(f"label {exc.args[0]!r} is not in labels {order}") from None
    c = len(order)
    return np.bincount(c * ti + pi, minlength=c * c).reshape(c, c)


def mean_class_accuracy(pred: Sequence[object], target: Sequence[object], *, labels: Sequence[object] | None = None,
                        empty: Literal["zero", "skip"] = "zero") -> float:
    """Mean over classes of per-class recall (diagonal / row sum of the confusion matrix).

    ``empty="zero"`` (default) is MMAction2's ``mean_class_accuracy``: a class with no test sample contributes
    0.0 (``hit / cnt if cnt else 0.0``), which pulls the mean down on small splits. With ``labels=None`` the
    classes are, as in MMAction2, those that occur among the targets *or the predictions* — so only a class that was
    predicted but never present contributes that 0.0; with explicit ``labels`` every listed class does.
    ``empty="skip"`` leaves classes without test samples out of the mean (the mean recall over present classes).

    >>> mean_class_accuracy([0, 1, 2], [0, 1, 1])                 # class 2 predicted, never present
    0.5
    >>> mean_class_accuracy([0, 1, 2], [0, 1, 1], empty="skip")
    0.75
    """
    if empty not in ("zero", "skip"):
        raise MetricError(f"empty must be 'zero' (MMAction2) or 'skip', got {empty!r}")
    p, t = _pair(pred, target)
    cm = confusion_matrix(p, t, _label_order(p, t, labels)).astype(np.float64)
    cnt = cm.sum(axis=1)
    hit = np.diag(cm)
    present = cnt > 0
    recall = np.where(present, hit / np.maximum(cnt, 1), 0.0)
    if empty == "skip":
        return float(recall[present].mean())
    return float(recall.mean())


def macro_f1(pred: Sequence[object], target: Sequence[object], *, labels: Sequence[object] | None = None) -> float:
    """Unweighted mean over classes of ``F1 = 2TP / (2TP + FP + FN)``.

    Classes default to the union of predicted and true labels (scikit-learn's ``f1_score(average="macro")``); a
    listed class that never occurs in either has no F1 and contributes 0.0 (scikit-learn's ``zero_division=0``).

    >>> round(macro_f1(["a", "a", "b"], ["a", "b", "b"]), 4)
    0.6667
    """
    p, t = _pair(pred, target)
    cm = confusion_matrix(p, t, _label_order(p, t, labels)).astype(np.float64)
    tp = np.diag(cm)
    fp = cm.sum(axis=0) - tp
    fn = cm.sum(axis=1) - tp
    den = 2 * tp + fp + fn
    f1 = np.where(den > 0, 2 * tp / np.maximum(den, 1), 0.0)
    return float(f1.mean())


def top_k_accuracy(scores: np.ndarray, target: Sequence[int], k: int = 1) -> float:
    """Fraction of samples whose true class index is among the ``k`` highest of ``scores (N, C)``.

    ``target (N,)`` class indices into the columns. As MMAction2 ``top_k_accuracy`` (``argsort(...)[:, -k:]``);
    ties are broken by a stable sort, so among equal scores the higher class index ranks first (MMAction2's
    default quicksort leaves tie order unspecified). ``k > C`` raises.

    >>> top_k_accuracy(np.array([[0.1, 0.7, 0.2], [0.5, 0.3, 0.2]]), [2, 2], k=2)
    0.5
    """
    s = as_float_array(scores, "scores")
    if s.ndim != 2 or s.shape[1] == 0:
        raise MetricError(f"expected scores of shape (N, C), got {s.shape}")
    if not np.isfinite(s).all():
        raise MetricError(f"scores contain {int((~np.isfinite(s)).sum())} non-finite values")
    t = np.asarray(target)
    if t.shape != (s.shape[0],):
        raise MetricError(f"expected one target class index per row, shape ({s.shape[0]},), got {t.shape}")
    if t.shape[0] == 0:
        raise MetricError("expected at least one sample, got 0")
    if t.dtype.kind not in "iu" or (t < 0).any() or (t >= s.shape[1]).any():
        raise MetricError(f"targets must be integer class indices in 0..{s.shape[1] - 1}, got {t.dtype} "
                          f"values {np.unique(t)[:5].tolist()}")
    if not (isinstance(k, (int, np.integer)) and 1 <= k <= s.shape[1]):
        raise MetricError(f"k must be an integer in 1..{s.shape[1]} (the number of classes), got {k!r}")
    top = np.argsort(s, axis=1, kind="stable")[:, -k:]
    return float((top == t[:, None]).any(axis=1).mean())


def top5_accuracy(scores: np.ndarray, target: Sequence[int]) -> float:
    """:func:`top_k_accuracy` with ``k=5``."""
    return top_k_accuracy(scores, target, k=5)


ACCURACY = Metric("accuracy", "higher", "fraction", "top-1 accuracy",
                  accuracy, reference="MMAction2 evaluation/functional/accuracy.py::top_k_accuracy (k=1)")
MEAN_CLASS_ACCURACY = Metric("mean_class_accuracy", "higher", "fraction",
                             "mean per-class recall; a class with no test sample counts 0 (MMAction2)",
                             mean_class_accuracy,
                             reference="MMAction2 evaluation/functional/accuracy.py::mean_class_accuracy")
MACRO_F1 = Metric("macro_f1", "higher", "fraction", "unweighted mean of per-class F1",
                  macro_f1, reference="scikit-learn f1_score(average='macro', zero_division=0)")
TOP5_ACCURACY = Metric("top5_accuracy", "higher", "fraction", "fraction of samples whose class is in the top 5 scores",
                       top5_accuracy, reference="MMAction2 evaluation/functional/accuracy.py::top_k_accuracy (k=5)")
