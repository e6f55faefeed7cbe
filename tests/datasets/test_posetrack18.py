import json
import shutil

import numpy as np
import pytest

from bench.datasets import posetrack18
from bench.datasets.frames import ImageFrames, VideoFrames
from bench.datasets.posetrack18 import POSETRACK17, PoseTrack18
from bench.core.errors import DatasetError
from bench.geometry.skeletons import convert
from tests.conftest import SAMPLES

CLIP = "000001_mpiinew_test"


@pytest.fixture(scope="module")
def sample():
    return PoseTrack18(SAMPLES / "posetrack18")


def test_sample_has_3_labelled_frames_and_the_5_frame_clip(sample):
    eps = {e.id: e for e in sample.episodes()}
    assert sorted(eps) == [CLIP, "003418_mpii_test", "009473_mpii_test", "012834_mpii_test"]
    labelled = [e for e in eps.values() if e.labelled.any()]
    assert sum(int(e.labelled.sum()) for e in labelled) == 3
    assert sum(int((e.track_ids >= 0).sum()) for e in labelled) == 14       # 14 person annotations
    ep = eps["012834_mpii_test"]
    assert ep.skeleton is POSETRACK17 and ep.joints2d.shape == (1, 11, 17, 3)
    assert ep.track_ids.tolist() == [list(range(11))] and ep.meta["nframes"] == 140
    np.testing.assert_array_equal(ep.head_boxes[0, 0], [378, 503, 44, 53])
    np.testing.assert_allclose(ep.boxes[0, 0], [322.3, 488.60028996999995, 166.39999999999998, 186.40836786])
    assert ep.joints2d[0, 0, 0].tolist() == [401, 530, 1]
    assert set(np.unique(ep.joints2d[..., 2])) <= {0.0, 1.0}
    assert [r.shape for r in ep.meta["ignore_regions"][0]] == [(152, 2), (18, 2), (28, 2), (57, 2)]
    clip = eps[CLIP]
    assert clip.joints2d.shape == (5, 0, 17, 3) and clip.track_ids.shape == (5, 0)
    assert not clip.labelled.any() and clip.num_frames == 5 and clip.fps == 30.0
    assert [e.id for e in sample.split("val")[1]] == ["003418_mpii_test", "009473_mpii_test", "012834_mpii_test"]
    assert [e.id for e in sample.split("unlabelled")[1]] == [CLIP]


def test_per_video_and_combined_files_agree():
    per_video = {e.id: e for e in PoseTrack18(SAMPLES / "posetrack18", clips=False).episodes()}
    combined = {e.id: e for e in PoseTrack18(SAMPLES / "posetrack18", annotations="combined",
                                             clips=False).episodes()}
    assert per_video.keys() == combined.keys()
    for k, a in per_video.items():
        b = combined[k]
        np.testing.assert_array_equal(a.joints2d, b.joints2d)
        np.testing.assert_array_equal(a.track_ids, b.track_ids)
        np.testing.assert_array_equal(a.head_boxes, b.head_boxes)


def test_frames_decode_for_labelled_frames_and_clip(sample):
    eps = {e.id: e for e in sample.episodes()}
    assert eps["003418_mpii_test"].frames().shape == (1, 1080, 1920, 3)
    clip = eps[CLIP].frames
    assert isinstance(clip, ImageFrames) and clip().shape == (5, 720, 1280, 3)
    video = VideoFrames(SAMPLES / "posetrack18" / "videos" / CLIP / f"{CLIP}.mp4")
    frames = video()
    assert len(video) == 5 and frames.shape == (5, 720, 1280, 3) and frames.dtype == np.uint8
    # the mp4 and the jpgs hold the same frames, each lossy-coded once
    assert np.abs(frames[2].astype(int) - clip[2].astype(int)).mean() < 10
    # a streaming re-run's view of some frames: the same images, decoded in order or read one by one
    from bench.datasets.frames import FrameSubset, iter_frames

    for source in (video, clip, lambda: frames):
        sub = FrameSubset(source, [1, 4])
        got = list(iter_frames(sub))
        assert len(sub) == 2 and len(got) == 2 and sub().shape == (2, 720, 1280, 3)
        for k, i in enumerate((1, 4)):
            ref = frames[i] if source is not clip else clip[i]
            np.testing.assert_array_equal(got[k], ref)
            np.testing.assert_array_equal(sub[k], ref)


def test_layout_maps_to_coco17_and_mpii16():
    pt = np.arange(17 * 3, dtype=float).reshape(1, 17, 3)
    coco = convert(pt, POSETRACK17, "coco17")
    assert np.isnan(coco[0, 1:3]).all() and (coco[0, [0, 3, 4]] == pt[0, [0, 3, 4]]).all()
    np.testing.assert_array_equal(coco[0, 5:], pt[0, 5:])
    mpii = convert(pt, POSETRACK17, "mpii16")
    np.testing.assert_array_equal(mpii[0, [8, 9]], pt[0, [1, 2]])           # upper_neck, head_top
    assert POSETRACK17.flip_pairs[0] == (3, 4)                               # ears first: head points do not flip


def _copy(tmp_path):
    root = tmp_path / "pt"
    shutil.copytree(SAMPLES / "posetrack18", root)
    path = root / "annotations" / "val" / "012834_mpii_test.json"
    return root, path, json.loads(path.read_text())


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["annotations"][3].pop("track_id"), r"annotation 3 \(id \d+\): missing key 'track_id'"),
    (lambda d: d["annotations"][0].update(keypoints=[0] * 45), r"keypoints \(17 x \[x, y, v\]\): expected a list "
                                                                 r"of 51 numbers, found 45 values"),
    (lambda d: d["annotations"][0].update(image_id=1), r"image_id 1 is not in 'images'"),
    (lambda d: d["annotations"][1].update(track_id=0), r"track_id 0 appears twice in image 10128340000"),
    (lambda d: d["images"][0].pop("vid_id"), r"images\[0\]: missing key 'vid_id'"),
    (lambda d: d["annotations"][0].update(bbox_head=[1, 2, 3]), r"bbox_head \[x, y, w, h\]: expected a list of 4"),
    (lambda d: d["images"][0].update(ignore_regions_x=[[1, 2]], ignore_regions_y=[[1]]), r"ignore region 0"),
])
def test_malformed_json_is_a_dataset_error(tmp_path, edit, match):
    root, path, data = _copy(tmp_path)
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(DatasetError, match=match) as info:
        PoseTrack18(root).episodes()
    assert "012834_mpii_test.json" in str(info.value)


def test_invalid_json_line_and_missing_image(tmp_path):
    root, path, data = _copy(tmp_path)
    path.write_text('{\n "images": [\n  {"id": 1,,}\n ]\n}\n')
    with pytest.raises(DatasetError, match=r"012834_mpii_test\.json:3: invalid JSON"):
        PoseTrack18(root).episodes()
    path.write_text(json.dumps(data))
    (root / "images" / "val" / "012834_mpii_test" / "000000.jpg").unlink()
    with pytest.raises(DatasetError, match=r"000000\.jpg: image file of image id 10128340000 \(video 012834\)"):
        PoseTrack18(root).episodes()


def test_write_round_trip(tmp_path, sample):
    src = sample.split("val")[1]
    posetrack18.write(src, tmp_path)
    back = {e.id: e for e in PoseTrack18(tmp_path).episodes()}
    assert sorted(back) == sorted(e.id for e in src)
    for a in src:
        b = back[a.id]
        np.testing.assert_array_equal(b.joints2d, a.joints2d)
        np.testing.assert_array_equal(b.track_ids, a.track_ids)
        np.testing.assert_array_equal(b.boxes, a.boxes)
        np.testing.assert_array_equal(b.head_boxes, a.head_boxes)
        np.testing.assert_array_equal(b.meta["image_ids"], a.meta["image_ids"])   # PoseTrack's id scheme
        np.testing.assert_array_equal(b.labelled, a.labelled)
        assert b.frames().shape == a.frames().shape
