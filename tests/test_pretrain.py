"""Pre-training on one dataset and testing on another (``bench run --pretrain-on``): retargeting, the runner's
contract with methods, keys and errors."""

from __future__ import annotations

import numpy as np
import pytest

from bench.datasets.registry import datasets
from bench.methods.registry import methods
from bench.methods.base import Method
from bench.core.errors import ConfigError
from bench.run.runner import run_cell
from bench.geometry.skeletons import COCO17, MPII16, UNITY18, coco17_to_layout, retarget
from bench.core.types import Prediction


@pytest.fixture(scope="module")
def aist():
    return datasets.get("aistpp")().episodes()[0]


def test_retarget_coco17_to_unity18_on_the_real_aistpp_sequence(aist):
    u = retarget(aist.joints3d, COCO17, UNITY18)
    assert u.shape == (aist.num_frames, 18, 3) and np.isfinite(u).all()
    c = {n: i for i, n in enumerate(COCO17.joints)}
    j = {n: i for i, n in enumerate(UNITY18.joints)}
    p = aist.joints3d
    np.testing.assert_allclose(u[:, j["Hips"]], 0.5 * (p[:, c["left_hip"]] + p[:, c["right_hip"]]))
    np.testing.assert_allclose(u[:, j["LeftLowerLeg"]], p[:, c["left_knee"]])
    np.testing.assert_allclose(u[:, j["RightHand"]], p[:, c["right_wrist"]])
    up = np.array([0.0, 1.0, 0.0])                                     # AIST++ is Y up
    for side in ("Left", "Right"):
        foot = u[:, j[f"{side}Toes"]] - u[:, j[f"{side}Foot"]]         # (T, 3)
        assert 0.1 < np.linalg.norm(foot, axis=1).mean() < 0.25        # a foot, in metres
        assert (foot @ up < 0).all()                                   # the ball of the foot is below the ankle
        face = p[:, c["nose"]] - 0.5 * (p[:, c["left_ear"]] + p[:, c["right_ear"]])
        assert (np.einsum("tc,tc->t", foot, face) > 0).mean() > 0.8   # and ahead of it, where the dancer faces
    spine = np.linalg.norm(u[:, j["Neck"]] - u[:, j["Hips"]], axis=1)
    assert 0.35 < spine.mean() < 0.65


def test_retarget_refuses_unknown_pairs_and_shapes(aist):
    with pytest.raises(ConfigError, match="no retargeting from layout 'unity18' to 'coco17'"):
        retarget(np.zeros((3, 18, 3)), UNITY18, COCO17)
    with pytest.raises(ConfigError, match=r"expected joints of shape \(T, 17, 3\)"):
        retarget(np.zeros((3, 16, 3)), COCO17, UNITY18)
    assert retarget(aist.joints3d, COCO17, COCO17) is aist.joints3d


def test_coco17_predictions_fill_another_layout():
    coco = np.random.default_rng(0).random((2, 1, 17, 3))
    mpii = coco17_to_layout(coco, MPII16)
    names = MPII16.joints
    np.testing.assert_array_equal(mpii[:, :, names.index("l_knee")], coco[:, :, COCO17.joints.index("left_knee")])
    for missing in ("pelvis", "thorax", "upper_neck", "head_top"):
        assert np.isnan(mpii[:, :, names.index(missing), :2]).all() and (mpii[:, :, names.index(missing), 2] == 0).all()


class _Recorder(Method):
    """Test method: remembers what the runner handed it; predicts the newest full-body measurement."""

    name = "test-pretrain-recorder"
    tasks = ("fusion",)
    fine_tunes = True
    calls: list[tuple[str, int, frozenset]] = []

    def pretrain(self, episodes, task):
        type(self).calls.append(("pretrain", len(episodes), frozenset(e.skeleton.name for e in episodes)))

    def fit(self, train, task):
        type(self).calls.append(("fit", len(train), frozenset(e.skeleton.name for e in train)))

    def predict(self, episodes):
        return [Prediction(episode_id=e.id, joints3d=np.nan_to_num(e.stream("full").joints)) for e in episodes]


class _NoFineTune(_Recorder):
    name = "test-pretrain-no-finetune"
    fine_tunes = False


@pytest.fixture()
def recorder():
    for cls in (_Recorder, _NoFineTune):
        methods.register(cls.name, cls)
    _Recorder.calls.clear()
    yield _Recorder
    for cls in (_Recorder, _NoFineTune):
        methods._entries.pop(cls.name, None)
        methods._loaded.pop(cls.name, None)


def test_runner_pretrains_in_the_tested_layout_then_fine_tunes(recorder, tmp_path):
    res = run_cell(recorder.name, "dlsam-sim", task="fusion", split="dlsam-1-2", pretrain="aistpp", store=tmp_path,
                   limit=1)
    # the real AIST++ sequence (COCO-17) was retargeted to the D-LSAM set's Unity-18 before the task prepared it
    # (one episode per delay), then the fold's own training side fine-tuned
    assert recorder.calls[0] == ("pretrain", 2, frozenset({"unity18"}))
    assert recorder.calls[1][0] == "fit" and recorder.calls[1][2] == frozenset({"unity18"})
    pre = res.record.key.pretrain
    assert pre.dataset == "aistpp" and pre.split == "all episodes" and pre.synthetic is False
    assert pre.spec == "aistpp"
    assert res.path.name.endswith("__pre-aistpp.json")
    again = run_cell(recorder.name, "dlsam-sim", task="fusion", split="dlsam-1-2", pretrain="aistpp", store=tmp_path,
                     limit=1)
    assert again.skipped and len(recorder.calls) == 2
    plain = run_cell(recorder.name, "dlsam-sim", task="fusion", split="dlsam-1-2", store=tmp_path, limit=1)
    assert not plain.skipped and plain.record.key.pretrain is None and plain.path != res.path


def test_runner_refuses_pretraining_a_method_that_cannot_fine_tune(recorder, tmp_path):
    with pytest.raises(ConfigError, match="cannot fine-tune"):
        run_cell(_NoFineTune.name, "dlsam-sim", task="fusion", split="dlsam-1-2", pretrain="aistpp", store=tmp_path)
    with pytest.raises(ConfigError, match="already tests on dlsam-sim"):
        run_cell(recorder.name, "dlsam-sim", task="fusion", split="dlsam-1-2", pretrain="dlsam-sim", store=tmp_path)
    with pytest.raises(ConfigError, match="split 'loso' has 4 folds"):
        run_cell(recorder.name, "aistpp", task="fusion", pretrain="service-sim:loso", store=tmp_path)
    with pytest.raises(ConfigError, match="no training episodes"):
        run_cell(recorder.name, "aistpp", task="fusion", pretrain="dlsam-sim:all", store=tmp_path)
    assert not list(tmp_path.glob("records/*.json"))
