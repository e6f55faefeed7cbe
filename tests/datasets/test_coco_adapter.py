import json
import shutil

import numpy as np
import pytest

from bench.datasets import coco
from bench.datasets.coco import COCOKeypoints
from bench.datasets.frames import ImageFrames
from bench.core.errors import DatasetError
from bench.io.coco_json import load_coco_keypoints_gt
from tests.conftest import SAMPLES

SIZES = {785: (425, 640), 40083: (333, 500), 196141: (429, 640), 197388: (392, 640)}   # (H, W) from the json


@pytest.fixture(scope="module")
def sample():
    return COCOKeypoints(SAMPLES / "coco")


def test_sample_has_4_images_and_14_persons(sample):
    eps = sample.episodes()
    assert [e.id for e in eps] == ["785", "40083", "196141", "197388"]
    assert [e.joints2d.shape[1] for e in eps] == [1, 3, 5, 5]
    assert sum(e.joints2d.shape[1] for e in eps) == 14
    ep = eps[0]
    assert ep.joints2d.shape == (1, 1, 17, 3) and ep.boxes.shape == (1, 1, 4) and ep.fps == 0.0
    # the reference's example: image 785, bbox [280.79, 44.73, 218.7, 346.68], keypoints [367, 81, 2, 374, 73, 2, ...]
    np.testing.assert_allclose(ep.boxes[0, 0], [280.79, 44.73, 218.7, 346.68])
    np.testing.assert_array_equal(ep.joints2d[0, 0, :2], [[367, 81, 2], [374, 73, 2]])
    assert ep.meta["file_name"] == "000000000785.jpg" and ep.meta["num_keypoints"].tolist() == [17]
    assert ep.meta["iscrowd"].tolist() == [False] and ep.meta["area"][0] == pytest.approx(27789.11055)
    assert eps[1].meta["num_keypoints"].tolist() == [14, 15, 0]
    assert len(sample.split("val")[1]) == 4 and sample.split("val")[0] == []


def test_episodes_agree_with_the_metric_reader(sample):
    gt = load_coco_keypoints_gt(SAMPLES / "coco" / "test_coco.json")
    kp = np.concatenate([e.joints2d[0] for e in sample.episodes()])
    ids = np.concatenate([e.meta["ann_ids"] for e in sample.episodes()])
    order = np.argsort(gt.ann_id)
    np.testing.assert_array_equal(kp[np.argsort(ids)], gt.keypoints[order])
    assert sample.ground_truth().keypoints.shape == (14, 17, 3)


def test_frames_decode_lazily_with_the_declared_sizes(sample):
    for ep in sample.episodes():
        assert isinstance(ep.frames, ImageFrames)
        img = ep.frames()
        assert img.shape == (1, *SIZES[int(ep.id)], 3) and img.dtype == np.uint8


def _copy(tmp_path):
    root = tmp_path / "coco"
    shutil.copytree(SAMPLES / "coco", root)
    path = root / "test_coco.json"
    return root, path, json.loads(path.read_text())


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["annotations"][2].pop("bbox"), r"annotation 2 \(id \d+\): missing key 'bbox'"),
    (lambda d: d["annotations"][0].update(keypoints=[1.0] * 48), r"annotation 0 .*keypoints expected 51 numbers"),
    (lambda d: d["annotations"][0].update(image_id=12345), r"image_id 12345 is not in 'images'"),
    (lambda d: d["images"][0].pop("file_name"), r"images\[0\]: missing key 'file_name'"),
    (lambda d: d.pop("annotations"), r"expected a top-level 'annotations' list"),
    (lambda d: d["annotations"][0]["keypoints"].__setitem__(2, 3), r"keypoint 0 visibility expected one of 0, 1, 2"),
    (lambda d: d["categories"][0]["keypoints"].__setitem__(1, "head_bottom"),
     r"keypoint 1 is 'head_bottom', expected 'left_eye' \(a PoseTrack file"),
])
def test_malformed_json_is_a_dataset_error(tmp_path, edit, match):
    root, path, data = _copy(tmp_path)
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(DatasetError, match=match) as info:
        COCOKeypoints(root).episodes()
    assert "test_coco.json" in str(info.value)


def test_invalid_json_names_the_line_and_missing_images(tmp_path):
    root, path, data = _copy(tmp_path)
    lines = path.read_text().splitlines()
    lines[9] = lines[9].rstrip(",")          # drop a comma inside "licenses"
    path.write_text("\n".join(lines))
    with pytest.raises(DatasetError, match=r"test_coco\.json:\d+: invalid JSON"):
        COCOKeypoints(root).episodes()
    path.write_text(json.dumps(data))
    (root / "000000196141.jpg").unlink()
    with pytest.raises(DatasetError, match=r"000000196141\.jpg: image file of image id 196141"):
        COCOKeypoints(root).episodes()


def test_write_round_trip_through_the_official_layout(tmp_path, sample):
    src = sample.episodes()
    coco.write(src, tmp_path)
    assert (tmp_path / "annotations" / "person_keypoints_val2017.json").is_file()
    back = COCOKeypoints(tmp_path).episodes()
    assert [e.id for e in back] == [e.id for e in src]
    for a, b in zip(src, back):
        np.testing.assert_array_equal(b.joints2d, a.joints2d)
        np.testing.assert_allclose(b.boxes, a.boxes)
        np.testing.assert_allclose(b.meta["area"], a.meta["area"])
        assert b.meta["num_keypoints"].tolist() == a.meta["num_keypoints"].tolist()
        assert b.frames().shape == a.frames().shape
        assert np.abs(b.frames().astype(int) - a.frames().astype(int)).mean() < 3.0   # JPEG re-encode at q95


def test_decoded_size_must_match_the_declared_size(tmp_path):
    root, path, data = _copy(tmp_path)
    data["images"][0]["width"] = 641
    path.write_text(json.dumps(data))
    ep = COCOKeypoints(root).episodes()[0]
    with pytest.raises(DatasetError, match=r"000000000785\.jpg: image: expected 641x425 pixels .*decoded 640x425"):
        ep.frames()
