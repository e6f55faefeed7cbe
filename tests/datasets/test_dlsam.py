import os
import pickle
from dataclasses import replace

import numpy as np
import pytest

from bench.datasets.dlsam import DLSAM, UPPER_JOINTS, write
from bench.core.errors import DatasetError
from bench.geometry.skeletons import UNITY18
from bench.core.types import Episode, Stream


def _seq(rng, t=12, iobt_joints=18, invalid=None):
    """One sequence dict as the release stores it: (T, J, 3) metres per source."""
    base = rng.normal(0.0, 0.3, (t, 18, 3)) + np.array([0.0, 1.0, 0.0])
    out = {"MultipleCameras": {"positions": base},
           "IOBT": {"positions": (base + rng.normal(0, 0.01, base.shape))[:, :iobt_joints]},
           "TDPT": {"positions": base[: t - 2] + rng.normal(0, 0.03, (t - 2, 18, 3))}}
    if invalid is not None:
        out["TDPT"]["invalid_indices"] = invalid
    return out


def _release(root, rng):
    """Two files: a train and a test file, with 18- and 10-joint IOBT arrays."""
    root.mkdir(parents=True, exist_ok=True)
    train = {"walk_01": _seq(rng, invalid=[3, 1]), "sit_02": _seq(rng, t=9, iobt_joints=10)}
    test = {"throw_01": _seq(rng, t=15)}
    (root / "motion_daily(1).pkl").write_bytes(pickle.dumps(train))
    (root / "motion_sport(2).pkl").write_bytes(pickle.dumps(test))
    return train, test


def test_loads_release_layout(tmp_path):
    train, test = _release(tmp_path / "dlsam", np.random.default_rng(0))
    ds = DLSAM(tmp_path / "dlsam")
    eps = {e.id: e for e in ds.episodes()}
    assert sorted(eps) == ["sit_02", "throw_01", "walk_01"]
    ep = eps["walk_01"]
    assert ep.skeleton is UNITY18 and ep.fps == 60.0 and ep.subject == ""
    assert ep.labels == {"category": "daily", "file_index": "1"}
    np.testing.assert_array_equal(ep.joints3d, train["walk_01"]["MultipleCameras"]["positions"])
    upper, full = ep.stream("upper"), ep.stream("full")
    assert upper.joint_index == UPPER_JOINTS and upper.delay == 0.0 and full.delay == 0.0
    # 18-joint IOBT: the first ten bones are kept, as the authors' positions_iobt[:, upper_body_indices]
    np.testing.assert_array_equal(upper.joints, train["walk_01"]["IOBT"]["positions"][:, :10])
    assert full.joints.shape == (10, 18, 3) and full.joint_index == tuple(range(18))
    np.testing.assert_allclose(full.timestamps, np.arange(10) / 60.0)
    assert ep.meta["invalid_indices"] == {"MultipleCameras": (), "IOBT": (), "TDPT": (1, 3)}
    assert ep.meta["iobt_joints_in_file"] == 18 and eps["sit_02"].meta["iobt_joints_in_file"] == 10
    np.testing.assert_array_equal(eps["sit_02"].stream("upper").joints, train["sit_02"]["IOBT"]["positions"])
    assert eps["throw_01"].labels == {"category": "sport", "file_index": "2"}


def test_splits_follow_file_index(tmp_path):
    _release(tmp_path / "dlsam", np.random.default_rng(1))
    ds = DLSAM(tmp_path / "dlsam")
    train, test = ds.split("dlsam-1-2")
    assert sorted(e.id for e in train) == ["sit_02", "walk_01"] and [e.id for e in test] == ["throw_01"]
    assert len(ds.split("all")[1]) == 3
    assert len(ds.revision) == 12 and ds.revision == DLSAM(tmp_path / "dlsam").revision


def test_write_round_trip(tmp_path):
    _release(tmp_path / "src", np.random.default_rng(2))
    eps = DLSAM(tmp_path / "src").episodes()
    write(eps, tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["motion_daily(1).pkl", "motion_sport(2).pkl"]
    back = {e.id: e for e in DLSAM(tmp_path / "out").episodes()}
    for ep in eps:
        b = back[ep.id]
        assert b.labels == ep.labels and b.meta["invalid_indices"] == ep.meta["invalid_indices"]
        np.testing.assert_array_equal(b.joints3d, ep.joints3d)
        for name in ("upper", "full"):
            np.testing.assert_array_equal(b.stream(name).joints, ep.stream(name).joints)
            np.testing.assert_array_equal(b.stream(name).timestamps, ep.stream(name).timestamps)
    # plain containers only: an unrestricted load sees dicts, lists and ndarrays
    raw = pickle.loads((tmp_path / "out" / "motion_daily(1).pkl").read_bytes())
    assert isinstance(raw["walk_01"]["TDPT"]["invalid_indices"], list)
    assert isinstance(raw["walk_01"]["IOBT"]["positions"], np.ndarray)


def test_write_marks_dropped_frames_invalid(tmp_path):
    rng = np.random.default_rng(3)
    truth = rng.normal(size=(6, 18, 3))
    upper = truth[:, :10].copy()
    upper[2] = np.nan                                           # a dropped VR frame
    ts = np.arange(6) / 60.0
    ep = Episode(id="s", dataset="synthetic", subject="", fps=60.0, skeleton=UNITY18,
                 labels={"category": "dance", "file_index": "2"}, joints3d=truth,
                 streams=(Stream("upper", upper, ts, UPPER_JOINTS), Stream("full", truth.copy(), ts, tuple(range(18)))))
    write([ep], tmp_path)
    (back,) = DLSAM(tmp_path).episodes()
    assert back.meta["invalid_indices"]["IOBT"] == (2,)
    np.testing.assert_allclose(back.stream("upper").joints[2], (truth[1, :10] + truth[3, :10]) / 2)
    with pytest.raises(DatasetError, match="expected the unity18 skeleton at 60 fps"):
        write([replace(ep, fps=30.0)], tmp_path / "x")
    with pytest.raises(DatasetError, match="expected labels category"):
        write([replace(ep, labels={"category": "cooking"})], tmp_path / "x")
    with pytest.raises(DatasetError, match="expected timestamps"):
        write([replace(ep, streams=(ep.streams[0], replace(ep.streams[1], timestamps=ts * 2)))], tmp_path / "x")


def _one(tmp_path, payload, name="motion_dance(1).pkl"):
    root = tmp_path / "dlsam"
    root.mkdir(exist_ok=True)
    (root / name).write_bytes(pickle.dumps(payload))
    return DLSAM(root)


def test_errors_name_the_file_and_what_was_expected(tmp_path):
    rng = np.random.default_rng(4)
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match=r"empty: expected motion_\{daily,dance,sport\}"):
        DLSAM(tmp_path / "empty").episodes()
    with pytest.raises(DatasetError, match="not found"):
        DLSAM(tmp_path / "missing")
    with pytest.raises(DatasetError, match=r"dance\(1\)\.pkl: expected a dict \{sequence_key"):
        _one(tmp_path, [1, 2]).episodes()
    with pytest.raises(DatasetError, match=r"sequence 'a': expected keys \['MultipleCameras', 'IOBT', 'TDPT'\], "
                                           r"found \['IOBT', 'MultipleCameras'\]"):
        _one(tmp_path, {"a": {k: v for k, v in _seq(rng).items() if k != "TDPT"}}).episodes()
    bad = _seq(rng)
    bad["TDPT"]["positions"] = bad["TDPT"]["positions"][:, :17]
    with pytest.raises(DatasetError, match=r"a\['TDPT'\]\['positions'\]: expected shape \(T>0, 18, 3\), found \(10, 17, 3\)"):
        _one(tmp_path, {"a": bad}).episodes()
    bad = _seq(rng)
    bad["IOBT"]["positions"] = bad["IOBT"]["positions"][:, :12]
    with pytest.raises(DatasetError, match=r"IOBT'\]\['positions'\]: expected shape \(T>0, 10 or 18, 3\)"):
        _one(tmp_path, {"a": bad}).episodes()
    bad = _seq(rng)
    bad["MultipleCameras"]["positions"][4, 2, 1] = np.nan
    with pytest.raises(DatasetError, match="1 non-finite values, first at frame 4"):
        _one(tmp_path, {"a": bad}).episodes()
    with pytest.raises(DatasetError, match=r"invalid_indices'\]: expected frames in 0..9, found 10"):
        _one(tmp_path, {"a": _seq(rng, invalid=[10])}).episodes()
    with pytest.raises(DatasetError, match=r"invalid_indices'\]: expected a list of frame integers"):
        _one(tmp_path, {"a": _seq(rng, invalid=["x"])}).episodes()
    with pytest.raises(DatasetError, match=r"expected a dict with key 'positions', found \['pos'\]"):
        _one(tmp_path, {"a": {**_seq(rng), "IOBT": {"pos": 1}}}).episodes()
    (tmp_path / "dlsam" / "motion_dance(1).pkl").write_bytes(pickle.dumps({"a": _seq(rng)})[:50])
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        DLSAM(tmp_path / "dlsam").episodes()


def test_duplicate_keys_across_files_are_refused(tmp_path):
    rng = np.random.default_rng(5)
    _one(tmp_path, {"a": _seq(rng)}, "motion_dance(1).pkl")
    ds = _one(tmp_path, {"a": _seq(rng)}, "motion_sport(1).pkl")
    with pytest.raises(DatasetError, match=r"sport\(1\)\.pkl: sequence 'a' appears again \(first in motion_dance"):
        ds.episodes()


class _Evil:
    def __reduce__(self):
        return (os.system, ("touch /tmp/bench_dlsam_pwned",))


def test_malicious_pickle_is_refused_and_runs_nothing(tmp_path):
    marker = "/tmp/bench_dlsam_pwned"
    if os.path.exists(marker):
        os.remove(marker)
    seq = _seq(np.random.default_rng(6))
    seq["IOBT"]["positions"] = _Evil()
    with pytest.raises(DatasetError, match=r"dance\(1\)\.pkl: expected a data pickle .*refused to load"):
        _one(tmp_path, {"a": seq}).episodes()
    assert not os.path.exists(marker)
