import random
from pathlib import Path

import numpy as np
import pytest

from bench.datasets.cad60 import (ACTIVITIES, LABELS, CAD60Dataset, _parse_lines_slowly, _parse_skeleton_bytes,
                                  read_activity_labels, read_skeleton, write)
from bench.core.errors import ConfigError, DatasetError
from bench.geometry.skeletons import CAD60
from bench.core.types import Episode
from tests.conftest import SAMPLES
from tests.datasets.text_numbers import outcome, spell_number


# -- factories --------------------------------------------------------------------------------------------------

def _row(frame: int, rng: np.random.Generator) -> list[str]:
    """One 171-value frame: orientation + ori_conf + x y z (mm) + pos_conf for joints 1-11, x y z + conf for 12-15."""
    vals = [str(frame)]
    for _ in range(11):
        vals += [f"{v:.6f}" for v in rng.normal(0, 1, 9)] + ["1"] + [f"{v:.3f}" for v in rng.normal(0, 800, 3)] + ["1"]
    for _ in range(4):
        vals += [f"{v:.3f}" for v in rng.normal(0, 800, 3)] + ["0"]
    return vals


def _skeleton_text(frames: int = 4, seed: int = 0, newline: str = "\n") -> str:
    rng = np.random.default_rng(seed)
    return "".join(",".join(_row(f + 1, rng)) + "," + newline for f in range(frames)) + "END" + newline


def _person(root, k: int, entries: dict[str, str], *, frames: int = 4):
    d = root / f"data{k}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "activityLabel.txt").write_text("".join(f"{i},{a},\n" for i, a in entries.items()) + "END\n")
    for n, seq in enumerate(entries):
        (d / f"{seq}.txt").write_text(_skeleton_text(frames, seed=k * 100 + n))
    return d


# -- the shipped label sample -----------------------------------------------------------------------------------

def test_real_label_sample_loads_leniently():
    ds = CAD60Dataset(SAMPLES / "cad60")
    eps = ds.episodes()
    assert len(eps) == 68 and {e.subject for e in eps} == {"Person1", "Person2", "Person3", "Person4"}
    assert {e.labels["action"] for e in eps} == set(LABELS) and len(LABELS) == 14
    first = eps[0]
    assert (first.id, first.subject, first.labels["action"]) == ("0512172825", "Person1", "still")
    assert first.joints3d is None and first.meta["skeleton"] == "missing (label-only sample)"
    # the sample's cut last line ("...,random" with no trailing comma and no END) is kept
    assert [e.labels["action"] for e in eps if e.subject == "Person4"][-1] == "random"
    assert ds.revision == CAD60Dataset(SAMPLES / "cad60").revision


def test_the_sample_quirk_is_rejected_by_the_strict_reader():
    path = SAMPLES / "cad60" / "activityLabel2.txt"
    assert read_activity_labels(path, strict=False)[-1] == ("0510165514", "random")
    with pytest.raises(DatasetError, match=r"activityLabel2.txt:17: expected '<10-digit id>,<activity>,', "
                                           r"found '0510165514,random'"):
        read_activity_labels(path)


def test_splits_on_the_sample():
    ds = CAD60Dataset(SAMPLES / "cad60")
    folds = ds.folds("loso")
    assert len(folds) == 4 and all(len(test) == 17 and len(train) == 51 for train, test in folds)
    train, test = ds.split("random-75-25")
    assert len(test) == 17 and not {e.id for e in train} & {e.id for e in test}
    assert [e.id for e in test] == [e.id for e in CAD60Dataset(SAMPLES / "cad60").split("random-75-25")[1]]
    # stratified: 'still' has 4 sequences (one per person) -> 1 test; 'opening pill container' 12 -> 3
    assert sum(e.labels["action"] == "still" for e in test) == 1
    assert sum(e.labels["action"] == "opening pill container" for e in test) == 3
    assert len(CAD60Dataset(SAMPLES / "cad60", classes="activities").episodes()) == 60
    with pytest.raises(ConfigError, match="classes must be"):
        CAD60Dataset(SAMPLES / "cad60", classes="some")


# -- strict reading of the dataN layout -------------------------------------------------------------------------

def test_hand_made_skeleton_columns_and_units(tmp_path):
    vals = ["7"] + ["0"] * 170
    vals[1:10] = [str(v) for v in range(1, 10)]              # HEAD orientation, row-major
    vals[10], vals[11:14], vals[14] = "1", ["100", "-200", "3000"], "1"     # ori_conf, HEAD x y z (mm), pos_conf
    vals[155:159] = ["-5", "6", "2500", "1"]                 # joint 12 = LEFT_HAND
    vals[167:171] = ["1", "2", "3", "0"]                     # joint 15 = RIGHT_FOOT, pos_conf 0
    p = tmp_path / "0000000001.txt"
    p.write_text(",".join(vals) + ",\r\nEND\r\n")             # CRLF endings are fine
    sk = read_skeleton(p)
    assert sk.frame_numbers.tolist() == [7]
    np.testing.assert_allclose(sk.positions[0, 0], [0.1, -0.2, 3.0])
    np.testing.assert_allclose(sk.positions[0, CAD60.index("LEFT_HAND")], [-0.005, 0.006, 2.5])
    np.testing.assert_allclose(sk.positions[0, CAD60.index("RIGHT_FOOT")], [0.001, 0.002, 0.003])
    np.testing.assert_array_equal(sk.orientations[0, 0], np.arange(1, 10).reshape(3, 3))
    assert sk.position_confidence[0, 0] == 1 and sk.position_confidence[0, 14] == 0
    assert sk.orientation_confidence.shape == (1, 11)


def test_layout_loads_with_meta(tmp_path):
    _person(tmp_path, 1, {"0512172825": "still", "0512171649": "talking on the phone"}, frames=5)
    _person(tmp_path, 2, {"0510160858": "still"})
    ds = CAD60Dataset(tmp_path)
    eps = ds.episodes()
    assert [e.subject for e in eps] == ["Person1", "Person1", "Person2"]
    ep = eps[0]
    assert ep.joints3d.shape == (5, 15, 3) and ep.confidence.shape == (5, 15) and ep.fps == 30.0
    assert ep.meta["orientations"].shape == (5, 11, 3, 3) and ep.meta["frame_numbers"].tolist() == [1, 2, 3, 4, 5]
    assert np.abs(ep.joints3d).max() < 5.0                   # metres, not millimetres
    assert len(ds.folds("loso")) == 2


@pytest.mark.parametrize("mutate, match", [
    (lambda ls: ls.__setitem__(2, ls[2][: len(ls[2]) // 2]), r"0000000001.txt:3: expected 171 comma-separated numbers "
                                                              r"and a trailing comma, found \d+ .*truncated line"),
    (lambda ls: ls.__setitem__(1, ls[1] + "5,"), r"0000000001.txt:2: expected 171 .* found 172"),
    (lambda ls: ls.__setitem__(1, ls[1].split(",", 1)[1]), r"0000000001.txt:2: expected 171 .* found 170"),
    (lambda ls: ls.__setitem__(3, ls[3].rstrip(",")), r"0000000001.txt:4: .*no trailing comma"),
    (lambda ls: ls.__setitem__(1, ",".join(["1", "abc"] + ls[1].split(",")[2:])),
     r"0000000001.txt:2: expected a number in column 2, found 'abc'"),
    (lambda ls: ls.__setitem__(0, "nan," + ls[0].split(",", 1)[1]), r"0000000001.txt:1: expected a finite number"),
    (lambda ls: ls.__setitem__(0, "1,," + ls[0].split(",", 2)[2]), r"0000000001.txt:1: expected a number in column 2"),
    (lambda ls: ls.insert(2, ""), r"0000000001.txt:3: expected 171"),
    (lambda ls: ls.__setitem__(-1, "EN"), r"0000000001.txt:5: expected a final line 'END'"),
    (lambda ls: ls.pop(), r"0000000001.txt:4: expected a final line 'END'"),
    (lambda ls: ls.__delitem__(slice(0, 4)), r"0000000001.txt:1: expected at least one frame"),
])
def test_malformed_skeleton_files(tmp_path, mutate, match):
    lines = _skeleton_text(4).splitlines()
    mutate(lines)
    p = tmp_path / "0000000001.txt"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=match):
        read_skeleton(p)


def test_malformed_layouts(tmp_path):
    with pytest.raises(DatasetError, match="expected folders data1/ .. data4/"):
        CAD60Dataset(tmp_path).episodes()                                  # an empty folder
    d = _person(tmp_path, 1, {"0512172825": "still"})
    (d / "activityLabel.txt").unlink()
    with pytest.raises(DatasetError, match=r"data1/activityLabel.txt: missing label file"):
        CAD60Dataset(tmp_path).episodes()
    (d / "activityLabel.txt").write_text("0512172825,still,\n")
    with pytest.raises(DatasetError, match=r"activityLabel.txt:1: expected a final line 'END'"):
        CAD60Dataset(tmp_path).episodes()
    (d / "activityLabel.txt").write_text("0512172825,still,\n051217282,still,\nEND\n")
    with pytest.raises(DatasetError, match=r"activityLabel.txt:2: expected a sequence id of exactly 10 digits"):
        CAD60Dataset(tmp_path).episodes()
    (d / "activityLabel.txt").write_text("0512172825,juggling,\nEND\n")
    with pytest.raises(DatasetError, match=r"activityLabel.txt:1: unknown activity 'juggling'"):
        CAD60Dataset(tmp_path).episodes()
    (d / "activityLabel.txt").write_text("0512172825,still,\n0512172825,random,\nEND\n")
    with pytest.raises(DatasetError, match=r"activityLabel.txt:2: sequence id 0512172825 listed twice"):
        CAD60Dataset(tmp_path).episodes()
    (d / "activityLabel.txt").write_text("0512172825,still,\n\n0000000009,random,\nEND\n")
    with pytest.raises(DatasetError, match=r"activityLabel.txt:2: expected .* found an empty line"):
        CAD60Dataset(tmp_path).episodes()
    (d / "activityLabel.txt").write_text("0512172825,still,\n0000000009,random,\nEND\nignored after END\n")
    with pytest.raises(DatasetError, match=r"0000000009.txt: sequence 0000000009 \(random\) is listed .* missing"):
        CAD60Dataset(tmp_path).episodes()


# -- the writer -------------------------------------------------------------------------------------------------

def test_write_then_read_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    eps = []
    for i, (subject, action) in enumerate([("Person1", "brushing teeth"), ("Person1", "still"),
                                          ("Person3", "cooking (chopping)"), ("visitor", "random")]):
        t = 6 + i
        q, _ = np.linalg.qr(rng.normal(size=(t, 11, 3, 3)))
        eps.append(Episode(id=f"0000{i:06d}" if i < 3 else "not-an-id", dataset="cad60", subject=subject, fps=30.0,
                           skeleton=CAD60, labels={"action": action},
                           joints3d=rng.normal(0, 0.8, (t, 15, 3)) + [0, 0, 2.5],
                           confidence=rng.integers(0, 2, (t, 15)).astype(float),
                           meta={"orientations": q, "orientation_confidence": np.ones((t, 11))}))
    write(eps, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data1", "data2", "data3"]   # visitor -> first free
    back = CAD60Dataset(tmp_path).episodes()
    assert len(back) == 4
    by_action = {e.labels["action"]: e for e in back}
    for ep in eps:
        got = by_action[ep.labels["action"]]
        np.testing.assert_allclose(got.joints3d, ep.joints3d, atol=1e-6)       # written to 1 µm (3 mm decimals)
        np.testing.assert_array_equal(got.confidence, ep.confidence)
        np.testing.assert_allclose(got.meta["orientations"], ep.meta["orientations"], atol=1e-6)
    assert by_action["still"].subject == "Person1" and by_action["cooking (chopping)"].subject == "Person3"
    assert by_action["random"].subject == "Person2" and len(by_action["random"].id) == 10
    assert set(ACTIVITIES) < set(LABELS)


# -- the reader against the one it replaced ---------------------------------------------------------------------
# The reader that bench.datasets.cad60 had before its whole-file fast path: a pandas fast path (kept here, not in
# the package, as the reference) in front of the line rule ``_parse_lines_slowly``, which the package still has as
# it was. The new reader must give the same table bit for bit, or the same error.

def _old_parse_skeleton_bytes(path, data):
    import io

    import pandas as pd

    stripped = data.rstrip()
    end_at = stripped.rfind(b"\n") + 1
    n_lines = stripped.count(b"\n") + 1 if stripped else 0
    if stripped[end_at:].rstrip(b"\r") != b"END":
        raise DatasetError("expected a final line 'END', found none (truncated file?)", path=path,
                           line=n_lines or None)
    body = stripped[:end_at]
    if not body:
        raise DatasetError("expected at least one frame line before 'END', found none", path=path, line=1)
    buf = np.frombuffer(body, dtype=np.uint8)
    before = np.flatnonzero(buf == 10) - 1
    before = np.maximum(before - (buf[np.maximum(before, 0)] == 13), 0)
    n = len(before)
    if (buf[before] == 44).all():
        try:
            table = pd.read_csv(io.BytesIO(body), header=None, dtype=np.float64, engine="c", low_memory=False,
                                skip_blank_lines=False).to_numpy()
        except (ValueError, pd.errors.ParserError):
            table = None
        if (table is not None and table.shape == (n, 172)
                and np.isfinite(table[:, :171]).all() and np.isnan(table[:, -1]).all()):
            return table[:, :171]
    return _parse_lines_slowly(path, body.split(b"\n")[:-1])


def _outcome(parse, data: bytes) -> tuple:
    return outcome(parse, Path("0000000001.txt"), data)


_ODD = ["-0.000", "0", "-0", "+1.5", " 2.5 ", "1_000", ".5", "5.", "007", "\t3", "-.25", "1E3", "\u0661\u0662",
        "12345678.9", "0.12345678", "-1234567.8", "123456789012345678901.25", "0.1000000000000000055511151231257827"]


def _random_file(r: random.Random, lines: int) -> bytes:
    eol = r.choice(["\n", "\n", "\r\n"])
    rows = [",".join(spell_number(r, _ODD) for _ in range(171)) + "," for _ in range(lines)]
    return (eol.join(rows) + eol + "END" + eol).encode("utf-8")


_JUNK = ["abc", "", "nan", "inf", "-inf", "1e999", "--1", "1.2.3", "0x1F", "1,2", " ", "1e", ".", "-", "+", "END",
         "\u0661x", "1-2", "1..", "NaN", "5e-", "\x00", "١.٢"]


def _mutate(r: random.Random, data: bytes) -> bytes:
    """One way a file goes bad (or, now and then, stays good): a junk field, a lost or extra comma, a blank line,
    a cut, a lost or doubled END, stray bytes."""
    lines = data.split(b"\n")
    k = r.randrange(max(len(lines) - 2, 1))
    kind = r.randrange(9)
    if kind == 0:
        fields = lines[k].split(b",")
        fields[r.randrange(len(fields) - 1)] = r.choice(_JUNK).encode("utf-8")
        lines[k] = b",".join(fields)
    elif kind == 1:
        lines[k] = lines[k].rstrip(b"\r").rstrip(b",")
    elif kind == 2:
        lines[k] = lines[k] + b"5,"
    elif kind == 3:
        lines.insert(k, b"")
    elif kind == 4:
        return data[:r.randrange(len(data))]
    elif kind == 5:
        lines = [ln for ln in lines if ln.rstrip(b"\r") != b"END"]
    elif kind == 6:
        lines.insert(len(lines) - 1, b"END")
    elif kind == 7:
        i = r.randrange(len(data))
        return data[:i] + bytes([r.randrange(256)]) + data[i + 1:]
    else:
        lines[k] = lines[k].replace(b",", b",,", 1)
    return b"\n".join(lines)


@pytest.mark.parametrize("seed", range(40))
def test_reader_matches_the_old_reader_on_random_files(seed):
    r = random.Random(seed)
    data = _random_file(r, r.randint(1, 6))
    assert _outcome(_parse_skeleton_bytes, data) == _outcome(_old_parse_skeleton_bytes, data)
    for _ in range(15):
        bad = _mutate(r, data)
        assert _outcome(_parse_skeleton_bytes, bad) == _outcome(_old_parse_skeleton_bytes, bad), bad[:200]


def test_reader_matches_the_old_reader_across_chunks():
    """Over 2^15 numbers the fast path works in chunks: odd fields on both sides of a chunk's edge."""
    r = random.Random(99)
    rows = [[f"{r.gauss(0, 900):.3f}" for _ in range(171)] for _ in range(400)]       # 68,400 fields
    for at in (32767, 32768, 32769, 65535, 65536):
        row, col = divmod(at, 171)
        rows[row][col] = r.choice(["1.5e-7", "+2", " 3 ", "123456789012.5", "0.000000123456789"])
    data = ("".join(",".join(row) + ",\n" for row in rows) + "END\n").encode()
    assert _outcome(_parse_skeleton_bytes, data)[0] == "ok"
    assert _outcome(_parse_skeleton_bytes, data) == _outcome(_old_parse_skeleton_bytes, data)


def test_a_quoted_number_is_refused_as_the_line_rule_says():
    """The old fast path (pandas' CSV reader) took '"1.5"' as 1.5, and '"1"0.5' as 10.5; the line rule (float)
    never did: now both say so."""
    vals = ["1"] + ["0.5"] * 170
    vals[3] = '"1.5"'
    data = (",".join(vals) + ",\nEND\n").encode()
    with pytest.raises(DatasetError, match=r"x.txt:1: expected a number in column 4, found '\"1.5\"'"):
        _parse_skeleton_bytes(Path("x.txt"), data)
    assert _old_parse_skeleton_bytes(Path("x.txt"), data)[0, 3] == 1.5          # what it used to do


@pytest.mark.parametrize("field, value", [
    (" 2.5 ", 2.5), ("+1.5", 1.5), ("1_000", 1000.0), ("1.5e-7", 1.5e-7), ("-0.000", -0.0), ("\u0661\u0662", 12.0),
    ("0.30000000000000004441", 0.30000000000000004), ("9007199254740993", 9007199254740992.0),
    ("2.2250738585072011e-308", 2.2250738585072011e-308),
])
def test_fields_read_as_float_reads_them(tmp_path, field, value):
    """Whatever Python's float takes (spaces around, a '+', underscores, an exponent, other scripts' digits)
    reads as float reads it, correctly rounded and with its sign (-0.0)."""
    vals = ["1"] + ["0.5"] * 170
    vals[7] = field
    p = tmp_path / "0000000001.txt"
    p.write_text(",".join(vals) + ",\n" + ",".join(["2"] + ["0.25"] * 170) + ",\nEND\n")
    got = _parse_skeleton_bytes(p, p.read_bytes())[0, 7]
    assert np.float64(got).tobytes() == np.float64(value).tobytes() == np.float64(float(field)).tobytes()


@pytest.mark.parametrize("text, match", [
    (b"{line}\nEND\n{line}\n", r"0000000001.txt:3: expected a final line 'END'"),          # frames after END
    (b"{line}\nEND\nEND\n", r"0000000001.txt:2: expected 171 .* found 1 values and no trailing comma"),
    (b"{line}\n1,2,1e999,{rest}\nEND\n", r"0000000001.txt:2: expected a finite number in column 3, found '1e999'"),
    (b"{line}\n1,2,\xff,{rest}\nEND\n", r"0000000001.txt:2: expected a number in column 3, found '\ufffd'"),
    (b"\n{line}\nEND\n", r"0000000001.txt:1: expected 171 .* found 0 values and no trailing comma"),
    (b"{line}\r\r\n{line}\r\nEND\r\n", None),                                        # CR CR LF: the line rule's
    (b"{line}  \n{line}\t\nEND\n", r"0000000001.txt:1: .* found 171 values and no trailing comma"),
])
def test_more_skeleton_files(tmp_path, text, match):
    """Frames after END, a doubled END, an overflowing number, a byte that is not UTF-8, a leading blank line; a
    line ending in CR CR LF is read (the line rule strips every CR), one ending in spaces is not."""
    line = b",".join([b"1"] + [b"0.5"] * 170) + b","
    p = tmp_path / "0000000001.txt"
    p.write_bytes(text.replace(b"{line}", line).replace(b"{rest}", b",".join([b"0.5"] * 168) + b","))
    assert _outcome(_parse_skeleton_bytes, p.read_bytes()) == _outcome(_old_parse_skeleton_bytes, p.read_bytes())
    if match is None:
        assert read_skeleton(p).positions.shape == (2, 15, 3)
        return
    with pytest.raises(DatasetError, match=match):
        read_skeleton(p)
