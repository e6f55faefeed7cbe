import json

import cv2
import numpy as np
import pytest

from bench.datasets import dance
from bench.datasets.dance import Dance
from bench.datasets.frames import ImageFrames, VideoFrames, iter_frames
from bench.core.errors import ConfigError, DatasetError
from bench.geometry.skeletons import COCO17
from bench.core.types import Episode

H, W = 48, 64


def _frames(t_n: int, seed: int) -> np.ndarray:
    """(T, H, W, 3) uint8 BGR: a flat colour per frame plus a moving white disc (smooth, so mp4v keeps it)."""
    rng = np.random.default_rng(seed)
    out = np.empty((t_n, H, W, 3), np.uint8)
    for t in range(t_n):
        out[t] = rng.integers(40, 200, size=3, dtype=np.uint8)
        cv2.circle(out[t], (10 + 4 * t, 24), 6, (255, 255, 255), -1)
    return out


def _episode(vid: str, t_n: int = 6, p_n: int = 2, tempo: str = "fast", seed: int = 0) -> Episode:
    rng = np.random.default_rng(seed)
    j = np.zeros((t_n, p_n, 17, 3))
    j[..., 0] = rng.uniform(0, W, (t_n, p_n, 17))
    j[..., 1] = rng.uniform(0, H, (t_n, p_n, 17))
    j[..., 2] = rng.choice([0, 1, 2], (t_n, p_n, 17))
    j[j[..., 2] == 0, :2] = 0.0                       # COCO: unlabelled keypoints are 0, 0, 0
    tracks = np.tile(np.array([3, 7][:p_n]), (t_n, 1))
    if p_n > 1:
        j[-1, 1] = np.nan                             # person 2 leaves in the last frame
        j[-1, 1, :, 2] = 0
        tracks[-1, 1] = -1
    boxes = np.concatenate([j[..., :2].min(2), j[..., :2].max(2) - j[..., :2].min(2)], axis=-1)
    frames = _frames(t_n, seed)
    return Episode(id=vid, dataset="dance", subject=f"s{seed}", fps=25.0, skeleton=COCO17,
                   labels={"tempo": tempo}, joints2d=j, boxes=boxes, track_ids=tracks,
                   frames=lambda: frames, meta={"moves": (("jump", 0, t_n // 2 - 1), ("spin", t_n // 2, t_n - 1))})


@pytest.mark.parametrize("media", ["images", "video"])
def test_write_then_read_round_trips(tmp_path, media):
    src = [_episode("v000", seed=0), _episode("v001", tempo="slow", seed=1)]
    dance.write(src, tmp_path, media=media)
    eps = Dance(tmp_path).episodes()
    assert [e.id for e in eps] == ["v000", "v001"]
    for a, b in zip(src, eps):
        assert b.joints2d.shape == a.joints2d.shape == (6, 2, 17, 3)
        np.testing.assert_array_equal(b.track_ids, a.track_ids)
        np.testing.assert_array_equal(b.joints2d, a.joints2d)            # JSON numbers: exact
        np.testing.assert_array_equal(b.boxes[b.track_ids >= 0], a.boxes[a.track_ids >= 0])
        assert np.isnan(b.boxes[-1, 1]).all() and np.isnan(b.joints2d[-1, 1, :, :2]).all()
        assert b.fps == 25.0 and b.subject == a.subject
        assert b.labels == {"tempo": a.labels["tempo"], "moves": "jump,spin", "category": "dance"}
        assert b.meta["moves"] == (("jump", 0, 2), ("spin", 3, 5))
        assert list(b.meta["frame_moves"]) == ["jump"] * 3 + ["spin"] * 3
        assert b.meta["media"] == media
        reader = b.frames
        assert isinstance(reader, VideoFrames if media == "video" else ImageFrames) and len(reader) == 6
        got = reader()
        assert got.shape == (6, H, W, 3) and got.dtype == np.uint8
        # JPEG q95 and mp4v are lossy: mean error of a few levels
        assert np.abs(got.astype(int) - a.frames().astype(int)).mean() < 6.0
        np.testing.assert_array_equal(reader[4], got[4])                 # random access = sequential decode
    assert Dance(tmp_path).revision == Dance(tmp_path).revision


def test_splits_test_and_random_80_20(tmp_path):
    src = [_episode(f"v{i:03d}", t_n=2, p_n=1, tempo=("slow", "fast")[i % 2], seed=i) for i in range(10)]
    dance.write(src, tmp_path)
    ds = Dance(tmp_path)
    assert len(ds.split("test")[1]) == 10 and ds.split("test")[0] == []
    train, test = ds.split("random-80-20")
    assert len(train) == 8 and len(test) == 2
    assert {e.labels["tempo"] for e in test} == {"slow", "fast"}      # stratified by tempo
    assert {e.id for e in train}.isdisjoint(e.id for e in test)
    assert [e.id for e in Dance(tmp_path).split("random-80-20")[1]] == [e.id for e in test]   # seeded


def _written(tmp_path):
    dance.write([_episode("v000")], tmp_path)
    path = tmp_path / "annotations" / "dance.json"
    return path, json.loads(path.read_text())


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["videos"][0].pop("tempo"), r"video.*missing key 'tempo'"),
    (lambda d: d["videos"][0].update(tempo="medium"), r"tempo expected one of slow, fast, found 'medium'"),
    (lambda d: d["videos"][0]["moves"].append({"move": "moonwalk", "start_frame": 0, "end_frame": 1}),
     r"move expected one of jump, .*found 'moonwalk'"),
    (lambda d: d["videos"][0]["moves"][1].update(start_frame=2), r"'spin' from frame 2 overlaps 'jump'"),
    (lambda d: d["videos"][0]["moves"][1].update(end_frame=6), r"end_frame < nframes \(6\)"),
    (lambda d: d["annotations"][0].pop("track_id"), r"annotation 0 \(id 1\): missing key 'track_id'"),
    (lambda d: d["annotations"][1].update(track_id=3), r"track_id 3 appears twice in image 1"),
    (lambda d: d["annotations"][0].update(keypoints=[0.0] * 48), r"keypoints expected 51 numbers"),
    (lambda d: d["annotations"][0].update(image_id=999), r"image_id 999 is not in 'images'"),
    (lambda d: d["images"][0].update(video_id="nope"), r"video_id 'nope' is not in 'videos'"),
    (lambda d: (d["images"].pop(2), d.update(annotations=[a for a in d["annotations"] if a["image_id"] != 3])),
     r"expected an image entry for each of its 6 frames, frame 2 has none"),
    (lambda d: d["images"][0].pop("frame_id"), r"images\[0\]: missing key 'frame_id'"),
    (lambda d: d.pop("videos"), r"expected a top-level 'videos' list"),
])
def test_malformed_files_name_file_and_problem(tmp_path, edit, match):
    path, data = _written(tmp_path)
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(DatasetError, match=match) as info:
        Dance(tmp_path).episodes()
    assert "dance.json" in str(info.value)


def test_invalid_json_names_line_and_missing_media(tmp_path):
    path, data = _written(tmp_path)
    text = json.dumps(data, indent=1).splitlines()
    text[3] = text[3] + " oops"
    path.write_text("\n".join(text))
    with pytest.raises(DatasetError, match=r"dance\.json:4: invalid JSON"):
        Dance(tmp_path).episodes()
    path.write_text(json.dumps(data))
    (tmp_path / "images" / "v000" / "000003.jpg").unlink()
    with pytest.raises(DatasetError, match=r"000003\.jpg: image file of image id 4 \(video 'v000', frame 3\)"):
        Dance(tmp_path).episodes()


def test_writer_refuses_bad_episodes(tmp_path):
    ep = _episode("v000")
    with pytest.raises(ConfigError, match="media must be"):
        dance.write([ep], tmp_path, media="gif")
    bad = Episode(id="x", dataset="dance", subject="", fps=25.0, skeleton=COCO17, labels={},
                  joints2d=ep.joints2d, frames=ep.frames)
    with pytest.raises(ConfigError, match=r"labels\['tempo'\]"):
        dance.write([bad], tmp_path)
    short = Episode(id="x", dataset="dance", subject="", fps=25.0, skeleton=COCO17, labels={"tempo": "slow"},
                    joints2d=ep.joints2d, frames=lambda: _frames(3, 0))
    with pytest.raises(ConfigError, match="yielded 3 images for the 6 frames"):
        dance.write([short], tmp_path)
    moved = Episode(id="x", dataset="dance", subject="", fps=25.0, skeleton=COCO17, labels={"tempo": "slow"},
                    joints2d=ep.joints2d, frames=ep.frames, meta={"moves": [("spin", 4, 9)]})
    with pytest.raises(ConfigError, match=r"move \('spin', 4, 9\) expected .* end < 6"):
        dance.write([moved], tmp_path)
    with pytest.raises(ConfigError, match=r"frame 0 expected dtype uint8"):
        list(iter_frames(lambda: iter([np.zeros((4, 4, 3))])))
