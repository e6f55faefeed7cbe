import numpy as np
import pytest

from bench.datasets.kard import ACTIVITIES, KARD, parse_take_name, read_joint_file, write
from bench.core.errors import DatasetError
from bench.geometry.skeletons import KARD15
from bench.core.types import Episode


def _frames_text(frames: int = 3, seed: int = 0, screen: bool = False, sep: str = " ") -> str:
    rng = np.random.default_rng(seed)
    lines = []
    for _ in range(frames * 15):
        if screen:
            x, y, z = rng.uniform(0, 640), rng.uniform(0, 480), rng.uniform(2000, 3000)
        else:
            x, y, z = rng.normal(0, 500), rng.normal(0, 500), rng.uniform(2000, 3000)
        lines.append(sep.join(f"{v:.5f}" for v in (x, y, z)))
    return "\n".join(lines) + "\n"


def _take(root, name: str, frames: int = 3, screen: bool = True, seed: int = 0):
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{name}_realworld.txt").write_text(_frames_text(frames, seed))
    if screen:
        (root / f"{name}_screen.txt").write_text(_frames_text(frames, seed + 1, screen=True))


def test_hand_made_take_units_and_layout(tmp_path):
    lines = [f"{j} {10 * j} {1000 + j}" for j in range(15)] * 2
    (tmp_path / "a04_s03_e02_realworld.txt").write_text("\n".join(lines))       # no final newline: fine
    scr = [f"{10 * j}\t{20 * j}  {2000 + j}" for j in range(15)] * 2              # tabs / double spaces: fine
    scr[1] = "700 100 2000"                                                       # outside the 640 px width
    (tmp_path / "a04_s03_e02_screen.txt").write_text("\n".join(scr) + "\n\n")     # trailing blank line: fine
    (tmp_path / "a04_s03_e02_depthmaps.txt").write_text("not read")
    (ep,) = KARD(tmp_path).episodes()
    assert (ep.id, ep.subject, ep.labels["action"], ep.meta["repetition"]) == ("a04_s03_e02", "s03", "Catch Cap", 2)
    assert ep.joints3d.shape == (2, 15, 3) and ep.fps == 30.0 and ep.skeleton is KARD15
    np.testing.assert_allclose(ep.joints3d[1, KARD15.index("Torso")], [0.008, 0.08, 1.008])   # line 9 of a block
    assert ep.joints2d.shape == (2, 1, 15, 3)
    np.testing.assert_allclose(ep.joints2d[0, 0, 2], [20, 40, 2])
    assert ep.joints2d[0, 0, 1, 2] == 1                                           # off-image: labelled, not visible
    np.testing.assert_allclose(ep.meta["screen_depth"][0, :3], [2.0, 2.0, 2.002])


def test_reader_matches_loadtxt(tmp_path):
    p = tmp_path / "a01_s01_e01_realworld.txt"
    p.write_text(_frames_text(20))
    np.testing.assert_array_equal(read_joint_file(p), np.loadtxt(p).reshape(-1, 15, 3))


@pytest.mark.parametrize("mutate, match", [
    (lambda ls: ls.__setitem__(4, "1.0 2.0"), r"realworld.txt:5: expected 3 whitespace-separated floats, found 2"),
    (lambda ls: ls.__setitem__(4, "1.0 2.0 3.0 4.0"), r"realworld.txt:5: expected 3 .* found 4 values"),
    (lambda ls: ls.__setitem__(7, "1.0 2.0 3.0."), r"realworld.txt:8: expected a float in column 3, found '3.0.'"),
    (lambda ls: ls.__setitem__(0, "x 2 3"), r"realworld.txt:1: expected a float in column 1, found 'x'"),
    (lambda ls: ls.__setitem__(16, "1 inf 3"), r"realworld.txt:17: expected a finite float in column 2"),
    (lambda ls: ls.insert(3, ""), r"realworld.txt:4: expected 3 whitespace-separated floats, found an empty line"),
    (lambda ls: ls.pop(), r"realworld.txt:44: expected 15 lines per frame \(a multiple of 15\), found 44 lines: "
                          r"the last frame, from line 31, has only 14"),
    (lambda ls: ls.__setitem__(slice(0, None), []), r"realworld.txt: expected 15 lines .* found an empty file"),
])
def test_malformed_joint_files(tmp_path, mutate, match):
    lines = _frames_text(3).splitlines()
    mutate(lines)
    p = tmp_path / "a01_s01_e01_realworld.txt"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=match):
        read_joint_file(p)
    with pytest.raises(DatasetError, match=match):
        KARD(tmp_path).episodes()


def test_malformed_folders(tmp_path):
    with pytest.raises(DatasetError, match=r"expected aAA_sSS_eNN_realworld.txt files .* found none"):
        KARD(tmp_path).episodes()                                               # an empty folder
    (tmp_path / "a1_s01_e01_realworld.txt").write_text(_frames_text(1))
    with pytest.raises(DatasetError, match=r"a1_s01_e01_realworld.txt: expected a file name aAA_sSS_eNN"):
        KARD(tmp_path).episodes()
    (tmp_path / "a1_s01_e01_realworld.txt").rename(tmp_path / "a19_s01_e01_realworld.txt")
    with pytest.raises(DatasetError, match=r"a19_s01_e01_realworld.txt: activity a19 .* outside a01..a18"):
        KARD(tmp_path).episodes()
    (tmp_path / "a19_s01_e01_realworld.txt").unlink()
    _take(tmp_path / "sub", "a02_s01_e01", frames=2)
    (tmp_path / "sub" / "a02_s01_e01_realworld.txt").unlink()
    with pytest.raises(DatasetError, match=r"a02_s01_e01_screen.txt: take a02_s01_e01 has a screen file but no"):
        KARD(tmp_path).episodes()
    (tmp_path / "sub" / "a02_s01_e01_realworld.txt").write_text(_frames_text(3))
    with pytest.raises(DatasetError, match=r"a02_s01_e01_screen.txt: expected as many frames as .* \(3\), found 2"):
        KARD(tmp_path).episodes()
    _take(tmp_path / "other", "a02_s01_e01", frames=3, screen=False)
    with pytest.raises(DatasetError, match=r"take a02_s01_e01 has two realworld files"):
        KARD(tmp_path).episodes()
    with pytest.raises(DatasetError, match="expected a take name"):
        parse_take_name("a02_s01")


def test_nested_folders_splits(tmp_path):
    for a in (1, 2, 3, 4):
        for s in (1, 2):
            for e in (1, 2, 3, 4):
                _take(tmp_path / f"a{a:02d}", f"a{a:02d}_s{s:02d}_e{e:02d}", frames=1, screen=False, seed=a + s + e)
    ds = KARD(tmp_path)
    assert len(ds.episodes()) == 32
    assert [len(test) for _, test in ds.folds("loso")] == [16, 16]
    train, test = ds.split("random-75-25")
    assert len(test) == 8 and all(sum(e.labels["action"] == ACTIVITIES[a] for e in test) == 2 for a in range(4))


def test_write_then_read_round_trip(tmp_path):
    rng = np.random.default_rng(5)
    eps = []
    for i, (subject, action) in enumerate([("s01", "Walk"), ("s01", "Walk"), ("s07", "Drink"), ("anna", "Bend")]):
        t = 4 + i
        j3 = rng.normal(0, 0.5, (t, 15, 3)) + [0, 0, 2.5]
        j2 = np.concatenate([rng.uniform(0, 640, (t, 1, 15, 1)), rng.uniform(0, 480, (t, 1, 15, 1)),
                             np.full((t, 1, 15, 1), 2.0)], axis=-1)
        eps.append(Episode(id=f"ep{i}", dataset="kard", subject=subject, fps=30.0, skeleton=KARD15,
                           labels={"action": action}, joints3d=j3, joints2d=j2 if i != 1 else None))
    write(eps, tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert "a14_s01_e01_screen.txt" in names and "a14_s01_e02_realworld.txt" in names
    assert "a14_s01_e02_screen.txt" not in names and "a12_s02_realworld.txt" not in names
    assert "a12_s02_e01_realworld.txt" in names                       # "anna" -> first free subject number
    back = {e.id: e for e in KARD(tmp_path).episodes()}
    for ep, take in zip(eps, ("a14_s01_e01", "a14_s01_e02", "a16_s07_e01", "a12_s02_e01")):
        got = back[take]
        np.testing.assert_allclose(got.joints3d, ep.joints3d, rtol=1e-7, atol=1e-9)   # 8 significant digits
        if ep.joints2d is not None:
            np.testing.assert_allclose(got.joints2d[..., :2], ep.joints2d[..., :2], rtol=1e-7)
            np.testing.assert_allclose(got.meta["screen_depth"], ep.joints3d[..., 2], rtol=1e-7)
        else:
            assert got.joints2d is None
    with pytest.raises(DatasetError, match="unknown activity"):
        write([Episode(id="x", dataset="kard", subject="s01", fps=30.0, skeleton=KARD15, labels={"action": "Jump"},
                       joints3d=np.zeros((1, 15, 3)))], tmp_path / "bad")
