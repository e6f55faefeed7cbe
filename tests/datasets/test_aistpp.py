import pickle
import shutil

import numpy as np
import pytest

from bench.datasets.aistpp import AISTPP, parse_sequence_name
from bench.datasets.base import resample_episode, safe_pickle_load
from bench.core.errors import DatasetError
from tests.conftest import SAMPLES


def test_real_sample_loads_in_metres(aistpp_episodes):
    (ep,) = aistpp_episodes
    assert ep.id == "gBR_sBM_cAll_d04_mBR0_ch03"
    assert ep.fps == 60.0 and ep.joints3d.shape == (720, 17, 3)
    # frame 0 nose of keypoints3d_optim is about (-8.99, 212.35, 24.37) cm in the file
    raw = safe_pickle_load(SAMPLES / "aistpp" / "keypoints3d" / f"{ep.id}.pkl")["keypoints3d_optim"]
    np.testing.assert_allclose(ep.joints3d, raw / 100.0)
    assert 1.5 < ep.joints3d[:, 0, 1].mean() < 2.5        # head about 2 m above the (raised) origin, Y up
    assert ep.labels["genre"] == "gBR" and ep.subject == "d04" and ep.meta["camera_setting"] == "setting1"


def test_splits_and_revision():
    ds = AISTPP(SAMPLES / "aistpp")
    train, test = ds.split("crossmodal")
    assert train == [] and test == []                      # ch03 is in neither crossmodal list
    assert len(ds.split("all")[1]) == 1
    assert len(ds.revision) == 12 and ds.revision == AISTPP(SAMPLES / "aistpp").revision


def test_resample_to_30fps_keeps_even_frames(aistpp_episodes):
    ep = resample_episode(aistpp_episodes[0], 30.0)
    assert ep.fps == 30.0 and ep.num_frames == 360
    np.testing.assert_allclose(ep.joints3d, aistpp_episodes[0].joints3d[::2])


def test_ignore_list_excludes(tmp_path):
    root = tmp_path / "aistpp"
    shutil.copytree(SAMPLES / "aistpp", root)
    with open(root / "splits" / "ignore_list.txt", "a") as fh:
        fh.write("\ngBR_sBM_cAll_d04_mBR0_ch03\n")
    with pytest.raises(DatasetError, match="no aistpp episodes"):
        AISTPP(root).episodes()


def test_bad_inputs_name_the_file(tmp_path):
    root = tmp_path / "aistpp"
    (root / "keypoints3d").mkdir(parents=True)
    with pytest.raises(DatasetError, match=r"keypoints3d: expected at least one"):
        AISTPP(root).episodes()
    path = root / "keypoints3d" / "gBR_sBM_cAll_d04_mBR0_ch01.pkl"
    path.write_bytes(pickle.dumps({"keypoints3d_optim": np.zeros((5, 16, 3))}))
    with pytest.raises(DatasetError, match=r"ch01.pkl: expected keypoints3d_optim of shape \(N, 17, 3\)"):
        AISTPP(root).episodes()
    path.write_bytes(pickle.dumps({"keypoints3d_optim": np.zeros((5, 17, 3))})[:40])
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        AISTPP(root).episodes()
    with pytest.raises(DatasetError, match="not found"):
        AISTPP(tmp_path / "missing")
    with pytest.raises(DatasetError, match="expected a sequence name"):
        parse_sequence_name("not_a_sequence")


class _Evil:
    def __reduce__(self):
        import os
        return (os.system, ("touch /tmp/bench_pwned",))


def test_malicious_pickle_is_refused_and_runs_nothing(tmp_path):
    marker = "/tmp/bench_pwned"
    import os
    if os.path.exists(marker):
        os.remove(marker)
    p = tmp_path / "evil.pkl"
    p.write_bytes(pickle.dumps({"keypoints3d_optim": _Evil()}))
    with pytest.raises(DatasetError, match="refused to load"):
        safe_pickle_load(p)
    assert not os.path.exists(marker)


def test_write_round_trip(aistpp_episodes, tmp_path):
    from bench.datasets.aistpp import write

    write(aistpp_episodes, tmp_path / "a", splits={"test": [aistpp_episodes[0].id], "ignore": []})
    back = AISTPP(tmp_path / "a")
    np.testing.assert_allclose(back.episodes()[0].joints3d, aistpp_episodes[0].joints3d, rtol=0, atol=1e-12)
    assert [e.id for e in back.split("crossmodal")[1]] == [aistpp_episodes[0].id]
