"""The official MPII PCKh (`bench score mpii GT.mat PRED.mat`) against an independent loop-by-loop reading of
HRNet's ``lib/dataset/mpii.py::evaluate`` on seeded predictions over the shipped ground truth (2958 persons)."""

from __future__ import annotations

import json

import numpy as np
import pytest

scipy_io = pytest.importorskip("scipy.io")

from bench.cli import main  # noqa: E402
from bench.io.mpii_mat import read_mpii_gt  # noqa: E402
from bench.report.score import score_mpii  # noqa: E402
from tests.conftest import SAMPLES  # noqa: E402

GT = SAMPLES / "mpii" / "mpii_gt_val.mat"


def _reference(gt, preds):
    """HRNet's protocol, one person and joint at a time: head size 0.6 x ||box corner 2 - corner 1||; a joint
    counts where annotated and is correct when its error / head size <= thr; per-joint percent; Mean weights the
    joints by their counts with pelvis (6) and thorax (7) left out; "Mean@0.1" is the threshold 0.11 row."""
    n = gt.num_persons

    def per_joint(thr):
        hits, counts = np.zeros(16), np.zeros(16)
        for i in range(n):
            box = gt.head_boxes[i]
            head = 0.6 * float(np.sqrt((box[1, 0] - box[0, 0]) ** 2 + (box[1, 1] - box[0, 1]) ** 2))
            for j in range(16):
                if gt.missing[i, j]:
                    continue
                counts[j] += 1
                err = float(np.sqrt(((preds[i, j] - gt.joints[i, j]) ** 2).sum()))
                hits[j] += err / head <= thr
        return 100.0 * hits / counts, counts

    out = {}
    for thr, tag in ((0.5, ""), (0.11, "@0.11")):
        pck, counts = per_joint(thr)
        keep = [j for j in range(16) if j not in (6, 7)]
        out["Mean" + tag] = sum(pck[j] * counts[j] for j in keep) / sum(counts[j] for j in keep)
        out["per_joint" + tag] = pck
    return out


@pytest.fixture(scope="module")
def seeded():
    gt = read_mpii_gt(GT)
    rng = np.random.default_rng(7)
    head = 0.6 * np.linalg.norm(gt.head_boxes[:, 1] - gt.head_boxes[:, 0], axis=1)
    noise = rng.normal(0, 1, gt.joints.shape) * head[:, None, None] * rng.uniform(0.05, 0.6, (gt.num_persons, 16, 1))
    return gt, gt.joints + noise


def test_official_pckh_equals_the_reference_reading_of_hrnet(seeded, tmp_path):
    gt, preds = seeded
    scipy_io.savemat(tmp_path / "pred.mat", {"preds": preds})
    ours = score_mpii(GT, tmp_path / "pred.mat")
    ref = _reference(gt, preds)
    assert ours["Mean"] == pytest.approx(ref["Mean"], abs=1e-9)
    assert ours["Mean@0.1 (HRNet)"] == pytest.approx(ref["Mean@0.11"], abs=1e-9)
    names = ("rank", "rkne", "rhip", "lhip", "lkne", "lank", "pelv", "thor", "neck", "head", "rwri", "relb", "rsho",
             "lsho", "lelb", "lwri")
    np.testing.assert_allclose([ours[f"PCKh@0.5[{n}]"] for n in names], ref["per_joint"], atol=1e-9)
    assert ours["Head"] == pytest.approx(ref["per_joint"][9])
    assert ours["Wrist"] == pytest.approx((ref["per_joint"][10] + ref["per_joint"][15]) / 2)
    keep = [j for j in range(16) if j not in (6, 7)]
    assert ours["Mean (unweighted)"] == pytest.approx(float(np.mean(ref["per_joint"][keep])))
    assert 20 < ours["Mean"] < 95 and ours["Mean@0.1"] < ours["Mean@0.1 (HRNet)"] < ours["Mean"]


def test_perfect_predictions_score_100_and_the_cli_prints_json(tmp_path, capsys):
    gt = read_mpii_gt(GT)
    scipy_io.savemat(tmp_path / "pred.mat", {"preds": gt.joints})
    assert main(["score", "mpii", str(GT), str(tmp_path / "pred.mat"), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["Mean"] == 100.0 and stats["Mean@0.1"] == 100.0


def test_bad_prediction_files_are_one_error(tmp_path, capsys):
    scipy_io.savemat(tmp_path / "short.mat", {"preds": np.zeros((3, 16, 2))})
    assert main(["score", "mpii", str(GT), str(tmp_path / "short.mat")]) == 2
    assert "expected (2958, 16, 2)" in capsys.readouterr().err
    (tmp_path / "junk.mat").write_bytes(b"not a mat file at all" * 10)
    assert main(["score", "mpii", str(GT), str(tmp_path / "junk.mat")]) == 2
    assert "junk.mat" in capsys.readouterr().err
