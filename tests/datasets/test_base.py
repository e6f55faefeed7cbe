import numpy as np
import pytest

from bench.datasets.base import leave_one_subject_out, random_fraction_split
from bench.core.errors import ConfigError
from bench.geometry.skeletons import COCO17
from bench.core.types import Episode


def _eps(n_subjects=3, per=8):
    return [Episode(id=f"s{s}_e{i}", dataset="toy", subject=f"s{s}", fps=30.0, skeleton=COCO17,
                    labels={"action": f"a{i % 4}"}, joints3d=np.zeros((2, 17, 3)))
            for s in range(n_subjects) for i in range(per)]


def test_leave_one_subject_out_holds_each_subject_out_once():
    eps = _eps()
    folds = leave_one_subject_out().folds(eps)
    assert len(folds) == 3
    for train, test in folds:
        (held,) = {e.subject for e in test}
        assert held not in {e.subject for e in train} and len(train) + len(test) == len(eps)
    assert sorted(e.id for _, test in folds for e in test) == sorted(e.id for e in eps)


def test_random_fraction_split_is_seeded_stratified_and_disjoint():
    eps = _eps()
    proto = random_fraction_split("75-25", "paper 003", 0.25, seed=0, stratify="action")
    (train, test), = proto.folds(eps)
    # 4 classes x 6 episodes: round(0.25 * 6) = 2 test episodes per class
    assert len(test) == 8 and not {e.id for e in train} & {e.id for e in test}
    assert all([e.labels["action"] for e in test].count(f"a{k}") == 2 for k in range(4))
    assert [e.id for e in proto.folds(eps)[0][1]] == [e.id for e in test]
    other = random_fraction_split("75-25", "paper 003", 0.25, seed=1, stratify="action").folds(eps)[0][1]
    assert {e.id for e in other} != {e.id for e in test}
    with pytest.raises(ConfigError, match="test_fraction"):
        random_fraction_split("x", "", 1.5)
