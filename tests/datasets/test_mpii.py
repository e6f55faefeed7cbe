import json
import math
import shutil

import numpy as np
import pytest

from bench.datasets import mpii
from bench.datasets.mpii import MPII, HEAD_SIZE_SOURCE
from bench.core.errors import DatasetError
from bench.metrics.pck import head_size_from_segment
from bench.geometry.skeletons import MPII16
from tests.conftest import SAMPLES


@pytest.fixture(scope="module")
def sample():
    return MPII(SAMPLES / "mpii")


def test_sample_has_5_persons_one_per_image(sample):
    eps = sample.episodes()
    assert len(eps) == 5 and sum(e.joints2d.shape[1] for e in eps) == 5
    assert all(e.skeleton is MPII16 and e.joints2d.shape == (1, 1, 16, 3) for e in eps)
    ep = next(e for e in eps if e.id == "005808361")
    raw = json.loads((SAMPLES / "mpii" / "test_mpii.json").read_text())[0]
    assert raw["image"] == "005808361.jpg"
    # MATLAB 1-based -> 0-based: file (804, 711) is pixel (803, 710)
    np.testing.assert_allclose(ep.joints2d[0, 0, :, :2], np.asarray(raw["joints"]) - 1.0)
    np.testing.assert_array_equal(ep.joints2d[0, 0, :, 2], raw["joints_vis"])
    # box: a square of side 200 x scale around the 0-based centre (965, 339)
    side = 200 * 4.718488
    np.testing.assert_allclose(ep.boxes[0, 0], [965 - side / 2, 339 - side / 2, side, side])
    # the official head boxes from mpii_gt_val.mat beside the annotations (persons 0-4 of it are these persons)
    assert ep.head_boxes.shape == (1, 1, 4) and "official head boxes" in ep.meta["head_size_source"]
    assert len(sample.split("val")[1]) == 5


def test_unannotated_joints_and_head_size_substitute(sample):
    ep = next(e for e in sample.episodes() if e.id == "051423444")
    j = ep.joints2d[0, 0]
    assert j[[0, 5]].tolist() == [[0, 0, 0], [0, 0, 0]]           # joints_vis 0, stored as [-1, -1]
    size = head_size_from_segment(j[None, :, :2], j[None, :, 2] > 0)
    assert np.isfinite(size).all() and 70 < size[0] < 90            # 0.75 x head_top - upper_neck (about 104 px)
    x, y, w, h = ep.head_boxes[0, 0]
    assert 0.6 * math.hypot(w, h) == pytest.approx(size[0], rel=1e-4)   # the official size, which it stands in for


def test_without_the_ground_truth_mat_the_substitute_is_named(tmp_path):
    root = tmp_path / "mpii"
    shutil.copytree(SAMPLES / "mpii", root)
    (root / "mpii_gt_val.mat").unlink()
    ep = MPII(root).episodes()[0]
    assert ep.head_boxes is None and ep.meta["head_size_source"] == HEAD_SIZE_SOURCE


def test_a_ground_truth_mat_of_other_persons_is_refused(tmp_path):
    import scipy.io

    from bench.core.errors import DatasetError

    root = tmp_path / "mpii"
    shutil.copytree(SAMPLES / "mpii", root)
    d = scipy.io.loadmat(root / "mpii_gt_val.mat")
    d["pos_gt_src"] = d["pos_gt_src"][:, :, ::-1]                       # persons in another order
    scipy.io.savemat(root / "mpii_gt_val.mat", {k: v for k, v in d.items() if not k.startswith("__")})
    with pytest.raises(DatasetError, match="person 0 does not match"):
        MPII(root).episodes()


def test_mmpose_center_shift_moves_the_box_down():
    ep = next(e for e in MPII(SAMPLES / "mpii", mmpose_center_shift=True).episodes() if e.id == "005808361")
    side = 200 * 4.718488
    assert ep.boxes[0, 0, 1] == pytest.approx(339 + 15 * 4.718488 - side / 2)


def test_frames_decode(sample):
    for ep in sample.episodes():
        img = ep.frames()
        assert img.ndim == 4 and img.shape[0] == 1 and img.shape[-1] == 3 and img.dtype == np.uint8
    assert next(e for e in sample.episodes() if e.id == "051423444").frames().shape == (1, 720, 1280, 3)


def _copy(tmp_path):
    root = tmp_path / "mpii"
    shutil.copytree(SAMPLES / "mpii", root)
    path = root / "test_mpii.json"
    return root, path, json.loads(path.read_text())


@pytest.mark.parametrize("edit, match", [
    (lambda d: d[1].pop("scale"), r"person 1: missing key\(s\) 'scale'"),
    (lambda d: d[0].update(joints=d[0]["joints"][:15]), r"person 0 \(005808361.jpg\): joints .*found shape \(15, 2\)"),
    (lambda d: d[0].update(joints_vis=[2] * 16), r"joints_vis expected 0 or 1, found 2"),
    (lambda d: d[2].update(scale=-1.0), r"scale expected a positive number"),
    (lambda d: d[0].update(center=["a", "b"]), r"center \[x, y\]: expected 2 number\(s\), found non-numbers"),
    (lambda d: d.__setitem__(0, 7), r"person 0: expected a JSON object"),
])
def test_malformed_json_is_a_dataset_error(tmp_path, edit, match):
    root, path, data = _copy(tmp_path)
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(DatasetError, match=match) as info:
        MPII(root).episodes()
    assert "test_mpii.json" in str(info.value)


def test_invalid_json_line_missing_image_and_not_a_list(tmp_path):
    root, path, data = _copy(tmp_path)
    text = path.read_text().splitlines()
    text[5] += "]"
    path.write_text("\n".join(text))
    with pytest.raises(DatasetError, match=r"test_mpii\.json:6: invalid JSON"):
        MPII(root).episodes()
    path.write_text(json.dumps({"persons": data}))
    with pytest.raises(DatasetError, match="expected a JSON list of persons"):
        MPII(root).episodes()
    path.write_text(json.dumps(data))
    (root / "004645041.jpg").unlink()
    with pytest.raises(DatasetError, match=r"004645041\.jpg: image '004645041\.jpg' of person 3"):
        MPII(root).episodes()


def test_write_round_trip_restores_the_matlab_file(tmp_path, sample):
    mpii.write(sample.episodes(), tmp_path)
    back = MPII(tmp_path).episodes()
    for a, b in zip(sample.episodes(), back):
        assert a.id == b.id
        np.testing.assert_allclose(b.joints2d, a.joints2d, atol=1e-9)
        np.testing.assert_allclose(b.boxes, a.boxes, atol=1e-9)
        assert b.frames().shape == a.frames().shape
    written = json.loads((tmp_path / "annotations" / "mpii_val.json").read_text())
    original = json.loads((SAMPLES / "mpii" / "test_mpii.json").read_text())
    for w, o in zip(written, original):
        assert w["image"] == o["image"] and w["joints_vis"] == o["joints_vis"]
        np.testing.assert_allclose(w["joints"], o["joints"], atol=1e-9)
        np.testing.assert_allclose(w["center"], o["center"], atol=1e-9)
