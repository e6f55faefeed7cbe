import json

import numpy as np
import pytest

from bench.datasets.gestures import GESTURES, Gestures, write
from bench.core.errors import DatasetError
from bench.geometry.skeletons import COCO17
from bench.core.types import Episode

HEADER = "subject,video,gesture,start_frame,end_frame\n"


def _mocap(root, video: str, t: int = 100, seed: int = 0):
    rng = np.random.default_rng(seed)
    (root / "mocap").mkdir(parents=True, exist_ok=True)
    arrays = {"joints": rng.normal(0, 0.5, (t, 17, 3)), "angles": rng.uniform(0, 180, (t, 4)),
              "confidence": rng.uniform(0, 1, (t, 17))}
    np.savez(root / "mocap" / f"{video}.npz", **arrays)
    return arrays


def _video(root, video: str, t: int = 12):
    cv2 = pytest.importorskip("cv2")
    (root / "videos").mkdir(parents=True, exist_ok=True)
    w = cv2.VideoWriter(str(root / "videos" / f"{video}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (64, 48))
    if not w.isOpened():
        pytest.skip("this OpenCV build cannot write mp4v")
    for k in range(t):
        w.write(np.full((48, 64, 3), 10 * k, np.uint8))
    w.release()


def _root(tmp_path, rows: str, *, meta=None):
    (tmp_path / "meta.json").write_text(json.dumps(meta or {"fps": 30.0}))
    (tmp_path / "labels.csv").write_text(HEADER + rows)
    return tmp_path


def test_loads_instances_sliced_to_their_frames(tmp_path):
    arrays = _mocap(tmp_path, "p01_t01")
    _mocap(tmp_path, "p02_t01", seed=1)
    root = _root(tmp_path, "p01,p01_t01,Help,10,39\np01,p01_t01,Park,40,99\np02,p02_t01,LetsGo,0,0\n")
    ds = Gestures(root)
    eps = ds.episodes()
    assert [e.id for e in eps] == ["p01_t01_000010_000039", "p01_t01_000040_000099", "p02_t01_000000_000000"]
    ep = eps[0]
    assert ep.labels["action"] == "Help" and ep.subject == "p01" and ep.fps == 30.0 and ep.skeleton is COCO17
    assert ep.num_frames == 30 and eps[2].num_frames == 1                      # 0-based, inclusive
    np.testing.assert_array_equal(ep.joints3d, arrays["joints"][10:40])
    np.testing.assert_array_equal(ep.angles, arrays["angles"][10:40])
    np.testing.assert_array_equal(ep.confidence, arrays["confidence"][10:40])
    assert ep.frames is None and ep.meta["recording_frames"] == 100
    assert [sorted({e.subject for e in test}) for _, test in ds.folds("loso")] == [["p01"], ["p02"]]
    assert len(GESTURES) == 8


def test_video_segment_reader(tmp_path):
    _video(tmp_path, "p03_t02", t=12)
    root = _root(tmp_path, "p03,p03_t02,ComeHere,4,7\n")
    (ep,) = Gestures(root).episodes()
    assert ep.joints3d is None and ep.meta["recording_frames"] == 12
    frames = list(ep.frames())
    assert len(frames) == 4 and frames[0].shape == (48, 64, 3)
    assert abs(int(frames[0].mean()) - 40) <= 6                                # frame 4 was drawn at grey 40
    with pytest.raises(DatasetError, match=r"labels.csv:2: end_frame 12 is past the end of 'p03_t02', which has 12"):
        Gestures(_root(tmp_path, "p03,p03_t02,ComeHere,4,12\n")).episodes()


@pytest.mark.parametrize("rows, match", [
    ("p01,p01_t01,Help,3.5,9\n", r"labels.csv:2: expected an integer start_frame \(0-based frame index\), found '3.5'"),
    ("p01,p01_t01,Help,0,x\n", r"labels.csv:2: expected an integer end_frame"),
    ("p01,p01_t01,Help,-1,9\n", r"labels.csv:2: expected start_frame >= 0"),
    ("p01,p01_t01,Help,0,9\np01,p01_t01,Help,9,3\n", r"labels.csv:3: expected start_frame <= end_frame .* 9 > 3"),
    ("p01,p01_t09,Help,0,9\n", r"labels.csv:2: unknown video 'p01_t09': neither videos/p01_t09.mp4 nor mocap"),
    ("p01,p01_t01,Help,0,100\n", r"labels.csv:2: end_frame 100 is past the end of 'p01_t01', which has 100 frames"),
    ("p01,p01_t01,Wave,0,9\n", r"labels.csv:2: unknown gesture 'Wave'"),
    ("p02,p01_t01,Help,0,9\n", r"labels.csv:2: expected video named '<subject>_<take>' for subject 'p02'"),
    ("p01,p01_t01,Help,0\n", r"labels.csv:2: expected 5 fields, found 4"),
    ("p01,p01_t01,Help,0,9\n\np01,p01_t01,Help,0,9\n", r"labels.csv:4: instance p01_t01 0..9 is listed twice"),
])
def test_malformed_labels(tmp_path, rows, match):
    _mocap(tmp_path, "p01_t01")
    with pytest.raises(DatasetError, match=match):
        Gestures(_root(tmp_path, rows)).episodes()


def test_malformed_files(tmp_path):
    with pytest.raises(DatasetError, match=r"meta.json: missing meta.json"):
        Gestures(tmp_path).episodes()                                          # an empty folder
    (tmp_path / "meta.json").write_text('{"fps": 30}')
    with pytest.raises(DatasetError, match=r"labels.csv: missing labels.csv"):
        Gestures(tmp_path).episodes()
    (tmp_path / "labels.csv").write_text("subject,video,gesture,start\np01,p01_t01,Help,0\n")
    with pytest.raises(DatasetError, match=r"labels.csv:1: missing columns \['start_frame', 'end_frame'\]"):
        Gestures(tmp_path).episodes()
    (tmp_path / "labels.csv").write_text(HEADER)
    with pytest.raises(DatasetError, match="no gestures episodes found"):
        Gestures(tmp_path).episodes()
    for meta, match in (({"fps": 0}, "positive number"), ({"fps": 30, "rate": 1}, r"unknown keys \['rate'\]"),
                        ({"fps": 30, "skeleton": "smpl"}, "unknown skeleton 'smpl'")):
        (tmp_path / "meta.json").write_text(json.dumps(meta))
        with pytest.raises(DatasetError, match=match):
            Gestures(tmp_path).episodes()
    _root(tmp_path, "p01,p01_t01,Help,0,9\n")
    (tmp_path / "mocap").mkdir()
    np.savez(tmp_path / "mocap" / "p01_t01.npz", joints=np.zeros((20, 15, 3)))
    with pytest.raises(DatasetError, match=r"p01_t01.npz: expected joints of shape \(T, 17, 3\)"):
        Gestures(tmp_path).episodes()
    np.savez(tmp_path / "mocap" / "p01_t01.npz", joints=np.zeros((20, 17, 3)), angles=np.zeros((19, 4)))
    with pytest.raises(DatasetError, match="same number of frames"):
        Gestures(tmp_path).episodes()
    (tmp_path / "mocap" / "p01_t01.npz").write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(DatasetError, match=r"p01_t01.npz: expected an npz archive of numeric arrays"):
        Gestures(tmp_path).episodes()


def test_own_gesture_list_and_extra_columns(tmp_path):
    _mocap(tmp_path, "p01_t01")
    (tmp_path / "labels.csv").write_text("subject,video,gesture,start_frame,end_frame,note\np01,p01_t01,Stop,0,9,ok\n")
    (tmp_path / "meta.json").write_text(json.dumps({"fps": 15, "gestures": ["Stop"], "skeleton": "coco17"}))
    (ep,) = Gestures(tmp_path).episodes()
    assert ep.labels["action"] == "Stop" and ep.fps == 15.0 and ep.meta["extra"] == {"note": "ok"}


def test_write_then_read_round_trip(tmp_path):
    rng = np.random.default_rng(2)
    eps = [Episode(id=f"e{i}", dataset="gestures", subject=s, fps=30.0, skeleton=COCO17, labels={"action": g},
                   joints3d=rng.normal(0, 0.4, (n, 17, 3)), angles=rng.uniform(0, 180, (n, 4)),
                   confidence=rng.uniform(0, 1, (n, 17)), meta=meta)
           for i, (s, g, n, meta) in enumerate([
               ("p01", "Help", 20, {"video": "p01_t01", "start_frame": 5}),
               ("p01", "Park", 10, {"video": "p01_t01", "start_frame": 40}),
               ("p02", "ComeCloser", 15, {})])]
    write(eps, tmp_path)
    back = Gestures(tmp_path).episodes()
    assert [e.id for e in back] == ["p01_t01_000005_000024", "p01_t01_000040_000049", "p02_e2_000000_000014"]
    for ep, got in zip(eps, back):
        assert got.labels["action"] == ep.labels["action"] and got.subject == ep.subject
        for key in ("joints3d", "angles", "confidence"):
            np.testing.assert_array_equal(getattr(got, key), getattr(ep, key))     # npz is lossless
    with pytest.raises(DatasetError, match="is not one of"):
        write([Episode(id="x", dataset="gestures", subject="p1", fps=30.0, skeleton=COCO17,
                       labels={"action": "Dance"}, angles=np.zeros((3, 4)))], tmp_path / "bad")
