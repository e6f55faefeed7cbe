"""Classification metrics by hand and against MMAction2's functions copied literally (accuracy.py)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.core.errors import MetricError
from bench.metrics.classification import (ACCURACY, MACRO_F1, MEAN_CLASS_ACCURACY, TOP5_ACCURACY, accuracy,
                                          confusion_matrix, macro_f1, mean_class_accuracy, per_subject_accuracy,
                                          top_k_accuracy, top5_accuracy)

# ---- Reference: open-mmlab/mmaction2 mmaction/evaluation/functional/accuracy.py (type checks trimmed). ----------


def mma_confusion_matrix(y_pred, y_real):
    label_set = np.unique(np.concatenate((y_pred, y_real)))
    num_labels = len(label_set)
    max_label = label_set[-1]
    label_map = np.zeros(max_label + 1, dtype=np.int64)
    for i, label in enumerate(label_set):
        label_map[label] = i
    y_pred_mapped = label_map[y_pred]
    y_real_mapped = label_map[y_real]
    confusion_mat = np.bincount(
        num_labels * y_real_mapped + y_pred_mapped,
        minlength=num_labels**2).reshape(num_labels, num_labels)
    return confusion_mat


def mma_mean_class_accuracy(scores, labels):
    pred = np.argmax(scores, axis=1)
    cf_mat = mma_confusion_matrix(pred, labels).astype(float)
    cls_cnt = cf_mat.sum(axis=1)
    cls_hit = np.diag(cf_mat)
    mean_class_acc = np.mean(
        [hit / cnt if cnt else 0.0 for cnt, hit in zip(cls_cnt, cls_hit)])
    return mean_class_acc


def mma_top_k_accuracy(scores, labels, topk=(1, )):
    res = []
    labels = np.array(labels)[:, np.newaxis]
    for k in topk:
        max_k_preds = np.argsort(scores, axis=1)[:, -k:][:, ::-1]
        match_array = np.logical_or.reduce(max_k_preds == labels, axis=1)
        topk_acc_score = match_array.sum() / match_array.shape[0]
        res.append(topk_acc_score)
    return res

# ------------------------------------------------------------------------------------------------------------------


PRED = ["wave", "sit", "sit", "walk", "wave", "sit"]
TRUE = ["wave", "sit", "walk", "walk", "sit", "sit"]


def test_accuracy_and_confusion_by_hand():
    assert accuracy(PRED, TRUE) == pytest.approx(4 / 6)
    cm = confusion_matrix(PRED, TRUE, labels=["sit", "walk", "wave"])
    # rows true, columns predicted
    assert cm.tolist() == [[2, 0, 1],   # true sit: 2 sit, 1 wave
                           [1, 1, 0],   # true walk: 1 sit, 1 walk
                           [0, 0, 1]]   # true wave: 1 wave
    assert confusion_matrix(PRED, TRUE, labels=["wave", "walk", "sit", "run"]).tolist()[3] == [0, 0, 0, 0]


def test_per_subject_accuracy():
    subjects = ["p1", "p1", "p2", "p2", "p2", "p3"]
    assert per_subject_accuracy(PRED, TRUE, subjects) == {"p1": 1.0, "p2": pytest.approx(1 / 3), "p3": 1.0}


def test_mean_class_accuracy_by_hand():
    # recall: sit 2/3, walk 1/2, wave 1/1
    assert mean_class_accuracy(PRED, TRUE) == pytest.approx((2 / 3 + 1 / 2 + 1) / 3)
    # an explicit class with no test sample: 0.0 under MMAction2's rule, left out with empty="skip"
    labels = ["sit", "walk", "wave", "run"]
    assert mean_class_accuracy(PRED, TRUE, labels=labels) == pytest.approx((2 / 3 + 1 / 2 + 1 + 0) / 4)
    assert mean_class_accuracy(PRED, TRUE, labels=labels, empty="skip") == pytest.approx((2 / 3 + 1 / 2 + 1) / 3)


def test_mean_class_accuracy_matches_mmaction2_including_predicted_only_class():
    rng = np.random.default_rng(3)
    for _ in range(20):
        scores = rng.normal(size=(30, 6))
        labels = rng.integers(0, 4, size=30)  # classes 4 and 5 never occur but may be predicted
        pred = np.argmax(scores, axis=1)
        assert mean_class_accuracy(pred, labels) == pytest.approx(mma_mean_class_accuracy(scores, labels))
        k = 3
        assert top_k_accuracy(scores, labels, k=k) == pytest.approx(mma_top_k_accuracy(scores, labels, (k,))[0])
        assert accuracy(pred, labels) == pytest.approx(mma_top_k_accuracy(scores, labels)[0])
        assert confusion_matrix(pred, labels, sorted(set(pred) | set(labels))).tolist() == \
            mma_confusion_matrix(pred, labels).tolist()


def test_macro_f1_by_hand():
    # sit: tp 2, fp 1 (a walk predicted sit), fn 1 -> 4/6; walk: tp 1, fp 0, fn 1 -> 2/3; wave: tp 1, fp 1, fn 0 -> 2/3
    assert macro_f1(PRED, TRUE) == pytest.approx((4 / 6 + 2 / 3 + 2 / 3) / 3)
    assert macro_f1(PRED, TRUE, labels=["sit", "walk", "wave", "run"]) == pytest.approx((4 / 6 + 2 / 3 + 2 / 3) / 4)
    assert macro_f1(TRUE, TRUE) == 1.0


def test_top_k_by_hand():
    scores = np.array([[0.1, 0.5, 0.4], [0.8, 0.15, 0.05], [0.2, 0.3, 0.5]])
    target = [2, 1, 0]
    assert top_k_accuracy(scores, target, k=1) == 0.0
    assert top_k_accuracy(scores, target, k=2) == pytest.approx(2 / 3)
    assert top_k_accuracy(scores, target, k=3) == 1.0
    s5 = np.tile(np.arange(6.0), (2, 1))
    assert top5_accuracy(s5, [0, 1]) == 0.5


def test_registry_entries():
    assert [m.name for m in (ACCURACY, MEAN_CLASS_ACCURACY, MACRO_F1, TOP5_ACCURACY)] == \
        ["accuracy", "mean_class_accuracy", "macro_f1", "top5_accuracy"]
    assert all(m.direction == "higher" and m.unit == "fraction" for m in (ACCURACY, MACRO_F1))


def test_bad_inputs():
    with pytest.raises(MetricError, match="same shape"):
        accuracy([1, 2], [1])
    with pytest.raises(MetricError, match="at least one sample"):
        accuracy([], [])
    with pytest.raises(MetricError, match="None labels"):
        accuracy(["a", None], ["a", "b"])
    with pytest.raises(MetricError, match="non-finite labels"):
        accuracy([1.0, np.nan], [1.0, 2.0])
    with pytest.raises(MetricError, match="'jump' is not in labels"):
        confusion_matrix(["jump"], ["sit"], labels=["sit"])
    with pytest.raises(MetricError, match="unique"):
        confusion_matrix(["sit"], ["sit"], labels=["sit", "sit"])
    with pytest.raises(MetricError, match="empty must be"):
        mean_class_accuracy([1], [1], empty="nan")
    with pytest.raises(MetricError, match="mixed types"):
        mean_class_accuracy([1, "a"], [1, 1])
    with pytest.raises(MetricError, match="non-finite"):
        top_k_accuracy(np.array([[np.nan, 1.0]]), [0])
    with pytest.raises(MetricError, match="k must be"):
        top_k_accuracy(np.ones((1, 3)), [0], k=4)
    with pytest.raises(MetricError, match="class indices"):
        top_k_accuracy(np.ones((1, 3)), [3])
    with pytest.raises(MetricError, match="one subject per sample"):
        per_subject_accuracy([1, 1], [1, 1], ["a"])
