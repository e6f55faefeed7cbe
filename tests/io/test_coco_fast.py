"""The COCO readers' fast path (bench.io.coco_fast) reads exactly what the dict path reads, or declines.

Differential checks: for a file, ``load_coco_keypoints_gt`` / ``load_coco_keypoint_results`` (fast path, then the
dict path where it declines) must give the arrays ``parse_*(json)`` gives, bit for bit (signs of zero included),
or raise the same error message. Shown on hand-made edge cases, on seeded files in several number formats, and
on mutated files (hypothesis).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given

from bench.core import safe_io
from bench.core.errors import DatasetError
from bench.io import coco_fast
from bench.io.coco_json import (load_coco_keypoint_results, load_coco_keypoints_gt, parse_coco_keypoint_results,
                                parse_coco_keypoints_gt)
from tests.conftest import SAMPLES
from tests.test_fuzz_parsers import FUZZ, mutate, mutations

GT = SAMPLES / "coco" / "test_coco.json"


def _same(a, b) -> None:
    for name in ("image_ids", "image_id", "ann_id", "keypoints", "bbox", "area", "iscrowd", "num_keypoints",
                 "score"):
        x, y = getattr(a, name, None), getattr(b, name, None)
        if x is None or y is None:
            assert x is None and y is None, name
            continue
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), name
        assert np.array_equal(np.signbit(x), np.signbit(y)), name
    assert getattr(a, "category_id", None) == getattr(b, "category_id", None)


def _outcome(fn):
    try:
        return fn(), None
    except DatasetError as exc:
        return None, str(exc)


def _check_gt(path: Path):
    got, err = _outcome(lambda: load_coco_keypoints_gt(path))
    want, want_err = _outcome(lambda: parse_coco_keypoints_gt(safe_io.read_json(path), path))
    assert err == want_err
    if want is not None:
        _same(got, want)
    return want


def _check_res(path: Path, gt) -> None:
    got, err = _outcome(lambda: load_coco_keypoint_results(path, gt))
    want, want_err = _outcome(lambda: parse_coco_keypoint_results(safe_io.read_json(path), gt, path))
    assert err == want_err
    if want is not None:
        _same(got, want)


def _results(gt_data: dict, rng: np.random.Generator, fmt) -> list[dict]:
    out = []
    for a in gt_data["annotations"]:
        kp = np.asarray(a["keypoints"], float) + rng.normal(0, 3, len(a["keypoints"]))
        out.append({"image_id": a["image_id"], "category_id": 1, "keypoints": [fmt(v) for v in kp],
                    "score": float(rng.random()), "bbox": a["bbox"]})
    return out


FORMATS = {
    "repr": float,                                      # 17 significant digits: float() for the long ones
    "2dp": lambda v: round(float(v), 2),
    "int": lambda v: int(round(v)),
    "float32": lambda v: float(np.float32(v)),
    "exp": lambda v: float(f"{v:.6e}"),
}


@pytest.mark.parametrize("fmt", list(FORMATS))
@pytest.mark.parametrize("compact", [True, False])
def test_fast_path_equals_dict_path_on_seeded_files(tmp_path: Path, fmt: str, compact: bool) -> None:
    data = json.loads(GT.read_text())
    rng = np.random.default_rng(len(fmt))
    for a in data["annotations"]:
        a["keypoints"] = [FORMATS[fmt](v) if i % 3 != 2 else int(v) for i, v in enumerate(a["keypoints"])]
    dump = (lambda d: json.dumps(d, separators=(",", ":"))) if compact else (lambda d: json.dumps(d, indent=1))
    gt_path, res_path = tmp_path / "gt.json", tmp_path / "res.json"
    gt_path.write_text(dump(data))
    res_path.write_text(dump(_results(data, rng, FORMATS[fmt])))
    assert coco_fast.gt_columns(gt_path.read_bytes()) is not None, "a plain file takes the fast path"
    gt = _check_gt(gt_path)
    assert coco_fast.result_columns(res_path.read_bytes(), gt.category_id, gt.num_joints) is not None
    _check_res(res_path, gt)


def test_number_lists_reads_json_numbers_as_json_does() -> None:
    tokens = ["0", "-0", "-0.0", "1", "-17", "3.25", "1e5", "1E-5", "-2.5e+3", "123456789012345678",
              "0.1000000014901161", "123.45678901234568", "9007199254740993.0", "5e-324", "1.7976931348623157e308"]
    raws = [f"[{t}]".encode() for t in tokens]
    got = coco_fast.number_lists(raws, 1)
    want = np.array([float(json.loads(t)) for t in tokens])
    assert got is None     # an integer literal of 18 digits is left to the dict path
    ok = [t for t in tokens if t != "123456789012345678"]
    got = coco_fast.number_lists([f"[{t}]".encode() for t in ok], 1)[:, 0]
    want = np.array([float(json.loads(t)) for t in ok])
    assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))


@pytest.mark.parametrize("raw", [b"[1,2]", b"[1,2,3,4]", b"[]", b"5", b'"1,2,3"', b"[1,[2],3]", b"[1,null,3]",
                                 b'[1,"2",3]', b"[1,true,3]", b"[1,1e400,3]", b'{"a":[1,2,3]}', b"null"])
def test_number_lists_declines_what_is_not_a_flat_list_of_three_finite_numbers(raw: bytes) -> None:
    assert coco_fast.number_lists([b"[0,0,0]", raw, b"[1,1,1]"], 3) is None


def _edit_gt(tmp_path: Path, edit) -> Path:
    data = json.loads(GT.read_text())
    edit(data)
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(data))
    return path


EDITS = {
    "iscrowd-bool": lambda d: d["annotations"][0].update(iscrowd=False),      # the dict path accepts a bool
    "id-float": lambda d: d["annotations"][1].update(id=3.0),
    "area-missing": lambda d: [a.pop("area") for a in d["annotations"]],
    "area-null": lambda d: d["annotations"][2].update(area=None),
    "huge-int-area": lambda d: d["annotations"][2].update(area=10 ** 30),
    "two-categories": lambda d: d["categories"].append(dict(d["categories"][0], id=2)),
    "other-category-annotation": lambda d: d["annotations"][0].update(category_id=2, keypoints="x"),
    "no-names": lambda d: d["categories"][0].pop("keypoints"),
    "non-ascii-info": lambda d: d.update(info={"description": "caf\u00e9"}),
    "nested-keypoints": lambda d: d["annotations"][3].update(keypoints=[[1, 2, 3]] * 17),
    "short-keypoints": lambda d: d["annotations"][3].update(keypoints=[1, 2, 3]),
    "negative-zero": lambda d: d["annotations"][3]["keypoints"].__setitem__(0, -0.0),
    "duplicate-image": lambda d: d["images"].append(dict(d["images"][0])),
    "unknown-image": lambda d: d["annotations"][0].update(image_id=999999),
}


@pytest.mark.parametrize("name", list(EDITS))
def test_edge_cases_of_the_gt_read_as_the_dict_path_reads_them(tmp_path: Path, name: str) -> None:
    _check_gt(_edit_gt(tmp_path, EDITS[name]))


def test_negative_zero_integer_reads_as_json_reads_it(tmp_path: Path) -> None:
    path = _edit_gt(tmp_path, lambda d: d["annotations"][0]["keypoints"].__setitem__(0, 123456.5))
    path.write_text(path.read_text().replace("123456.5", "-0", 1))
    assert coco_fast.gt_columns(path.read_bytes()) is not None
    gt = _check_gt(path)
    assert gt.keypoints[0, 0, 0] == 0 and not np.signbit(gt.keypoints[0, 0, 0])


RES_EDITS = {
    "first-without-bbox": lambda r: r[0].pop("bbox"),
    "later-without-bbox": lambda r: r[3].pop("bbox"),
    "segmentation": lambda r: r[0].update(segmentation=[[1, 2, 3, 4]]),
    "segmentation-without-bbox": lambda r: (r[0].pop("bbox"), r[0].update(segmentation=[[1, 2, 3, 4]])),
    "string-score": lambda r: r[1].update(score="0.5"),
    "other-category": lambda r: r[1].update(category_id=7, keypoints=None, score="x"),
    "unknown-image": lambda r: r[2].update(image_id=123456789),
    "nan-keypoint": lambda r: r[2]["keypoints"].__setitem__(4, float("nan")),
    "empty": lambda r: r.clear(),
}


@pytest.mark.parametrize("name", list(RES_EDITS))
def test_edge_cases_of_results_read_as_the_dict_path_reads_them(tmp_path: Path, name: str) -> None:
    gt = load_coco_keypoints_gt(GT)
    res = _results(json.loads(GT.read_text()), np.random.default_rng(0), float)
    RES_EDITS[name](res)
    path = tmp_path / "res.json"
    path.write_text(json.dumps(res))
    _check_res(path, gt)


@FUZZ
@given(mutations())
def test_mutated_gt_reads_as_the_dict_path_reads_it(tmp_path_factory, m) -> None:
    path = tmp_path_factory.mktemp("gt") / "gt.json"
    path.write_bytes(mutate(GT.read_bytes(), m))
    _check_gt(path)     # not JSON at all: both refuse it through safe_io, with the same message


@FUZZ
@given(mutations())
def test_mutated_results_read_as_the_dict_path_reads_them(tmp_path_factory, m) -> None:
    gt = load_coco_keypoints_gt(GT)
    res = json.dumps(_results(json.loads(GT.read_text()), np.random.default_rng(1), float)).encode()
    path = tmp_path_factory.mktemp("res") / "res.json"
    path.write_bytes(mutate(res, m))
    _check_res(path, gt)


def test_invalid_utf8_in_a_skipped_string_is_refused_as_the_dict_path_refuses_it(tmp_path: Path) -> None:
    path = _edit_gt(tmp_path, lambda d: d.update(info={"description": "SENTINEL"}))
    path.write_bytes(path.read_bytes().replace(b"SENTINEL", b"caf\xe9"))
    _check_gt(path)
    with pytest.raises(DatasetError, match="expected UTF-8"):
        load_coco_keypoints_gt(path)

