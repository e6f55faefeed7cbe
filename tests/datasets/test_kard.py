import random

import numpy as np
import pytest

from bench.datasets.kard import ACTIVITIES, KARD, _parse_lines_slowly, parse_take_name, read_joint_file, write
from bench.core.errors import DatasetError
from bench.geometry.skeletons import KARD15
from bench.core.types import Episode
from tests.datasets.text_numbers import outcome, spell_number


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


# -- the reader against the one it replaced ---------------------------------------------------------------------
# The reader that bench.datasets.kard had before its whole-file fast path: a pandas fast path (kept here, not in
# the package, as the reference) in front of the line rule ``_parse_lines_slowly``, which the package still has as
# it was. The new reader must give the same array bit for bit, or the same error.

def _old_read_joint_file(path):
    import io

    import pandas as pd

    from bench.core import safe_io

    data = safe_io.read_bytes(path, kind="text")
    body = data.rstrip()
    if not body:
        raise DatasetError("expected 15 lines of 3 floats per frame, found an empty file", path=path)
    body += b"\n"
    lines = body.count(b"\n")
    try:
        values = pd.read_csv(io.BytesIO(body), header=None, sep=" ", dtype=np.float64, engine="c",
                             low_memory=False, skip_blank_lines=False).to_numpy()
    except (ValueError, pd.errors.ParserError):
        values = None
    if values is None or values.shape != (lines, 3) or not np.isfinite(values).all():
        values = _parse_lines_slowly(path, body.split(b"\n")[:-1])
    if lines % 15:
        first = lines - lines % 15 + 1
        raise DatasetError(f"expected 15 lines per frame (a multiple of 15), found {lines} lines: the last frame, "
                           f"from line {first}, has only {lines % 15}", path=path, line=lines)
    return values.reshape(-1, 15, 3)


_ODD = ["-0.000", "+1.5", "1_000", ".5", "5.", "007", "-.25", "1E3", "12345678.9", "0.12345678", "1234567890123.25"]


def _random_file(r: random.Random, frames: int) -> bytes:
    eol = r.choice(["\n", "\n", "\r\n"])
    sep = r.choice([" ", " ", " ", "\t", "  "])
    lines = [sep.join(spell_number(r, _ODD, (-5, 5)) for _ in range(3)) for _ in range(15 * frames)]
    return (eol.join(lines) + eol * r.randint(1, 3)).encode()


_JUNK = ["abc", "nan", "inf", "-inf", "1e999", "--1", "1.2.3", "0x1F", "1 2", "", "1e", ".", "-", "+", "\x00",
         "1-2", "NaN", "\xff", "1,5", "\x0b"]


def _mutate(r: random.Random, data: bytes) -> bytes:
    """One way a file goes bad (or stays good): a junk field, a line lost, doubled or blank, a cut, a stray byte."""
    lines = data.split(b"\n")
    k = r.randrange(max(len(lines) - 1, 1))
    kind = r.randrange(6)
    if kind == 0:
        fields = lines[k].split(b" ")
        fields[r.randrange(len(fields))] = r.choice(_JUNK).encode("latin-1")
        lines[k] = b" ".join(fields)
    elif kind == 1:
        del lines[k]
    elif kind == 2:
        lines.insert(k, lines[k])
    elif kind == 3:
        lines.insert(k, b"")
    elif kind == 4:
        return data[:r.randrange(len(data))]
    else:
        i = r.randrange(len(data))
        return data[:i] + bytes([r.randrange(256)]) + data[i + 1:]
    return b"\n".join(lines)


@pytest.mark.parametrize("seed", range(30))
def test_reader_matches_the_old_reader_on_random_files(tmp_path, seed):
    r = random.Random(seed)
    p = tmp_path / "a01_s01_e01_realworld.txt"
    data = _random_file(r, r.randint(1, 3))
    for case in [data] + [_mutate(r, data) for _ in range(12)]:
        p.write_bytes(case)
        assert outcome(read_joint_file, p) == outcome(_old_read_joint_file, p), case[:200]


def test_reader_matches_the_old_reader_across_chunks(tmp_path):
    """Over 2^15 numbers the fast path works in chunks: odd fields on both sides of a chunk's edge."""
    r = random.Random(7)
    rows = [[f"{r.gauss(0, 900):.8g}" for _ in range(3)] for _ in range(15 * 1000)]       # 45,000 fields
    for at in (32767, 32768, 32769):
        rows[at // 3][at % 3] = r.choice(["1.5e-7", "+2", "123456789012.5", "0.000000123456789"])
    p = tmp_path / "a01_s01_e01_realworld.txt"
    p.write_text("".join(" ".join(row) + "\n" for row in rows))
    assert outcome(read_joint_file, p)[0] == "ok"
    assert outcome(read_joint_file, p) == outcome(_old_read_joint_file, p)


def test_a_quoted_number_is_refused_as_the_line_rule_says(tmp_path):
    """The old fast path (pandas' CSV reader) took '"1.5"' as 1.5; the line rule (float) never did: now both
    say so."""
    lines = _frames_text(1).splitlines()
    lines[2] = '1 "1.5" 3'
    p = tmp_path / "a01_s01_e01_realworld.txt"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"realworld.txt:3: expected a float in column 2, found '\"1.5\"'"):
        read_joint_file(p)
    assert _old_read_joint_file(p)[0, 2, 1] == 1.5                                      # what it used to do


@pytest.mark.parametrize("text, match", [
    (" \n\t\n", r"realworld.txt: expected 15 lines of 3 floats per frame, found an empty file"),
    ("{frame}1 nan 3\n", r"realworld.txt:16: expected a finite float in column 2, found 'nan'"),
    ("{frame}1 2 1e999\n", r"realworld.txt:16: expected a finite float in column 3, found '1e999'"),
    ("{frame}1 \xff 3\n", r"realworld.txt:16: expected a float in column 2, found '\ufffd'"),
    ("{frame_crlf}", None),                                                               # CR LF endings
    ("{frame}{frame}\n\n \n", None),                                                      # trailing blank lines
    ("\n{frame}", r"realworld.txt:1: expected 3 whitespace-separated floats, found an empty line"),
])
def test_more_joint_files(tmp_path, text, match):
    """A whitespace-only file, NaN, an overflowing number, a byte that is not UTF-8, a leading blank line; CR LF
    endings and trailing blank lines are read."""
    frame = "".join(f"{j} {2 * j}.5 -{j}.25\n" for j in range(15))
    p = tmp_path / "a01_s01_e01_realworld.txt"
    p.write_bytes(text.format(frame=frame, frame_crlf=frame.replace("\n", "\r\n")).encode("latin-1"))
    assert outcome(read_joint_file, p) == outcome(_old_read_joint_file, p)
    if match is None:
        assert read_joint_file(p).shape[1:] == (15, 3)
        return
    with pytest.raises(DatasetError, match=match):
        read_joint_file(p)
