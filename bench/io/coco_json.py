"""COCO keypoint files: a ground-truth ``person_keypoints_*.json`` and a results list, read into the arrays of
:mod:`bench.metrics.coco`.

Every malformed input is a :class:`bench.core.errors.DatasetError` naming the file (and the line for invalid JSON), the
annotation (index and id) and what was expected. Columns are converted whole; only when that fails is the file
walked again to find the first bad entry, so valid files pay for no per-entry checks in Python. The file loaders
first try :mod:`bench.io.coco_fast` (a typed decode of the bytes straight to arrays, keys the harness does not
use skipped); it declines whatever it cannot read exactly as the dict path would, and the dict path then reads
the file (tests/io/test_coco_fast.py checks the two give the same arrays or the same error).

What is read as pycocotools reads it:

- Only the GT's one category is evaluated: annotations and detections of any other ``category_id`` are skipped
  (pycocotools filters both by ``catIds``). A GT with several categories is refused (not a keypoint file).
- A detection's area (used only to ignore unmatched detections outside medium/large) is the keypoints' extent, or
  ``bbox_w * bbox_h`` when the *first* detection carries a non-empty ``bbox`` (``loadRes`` picks its branch on
  the first result). Other keys of a detection (``bbox`` otherwise, ``id``, ``area``) are not used.

Where pycocotools asserts or crashes, this raises a DatasetError instead: results on an image that is not in the
GT, a results file that is not a list, GT annotations on images missing from ``images``, a missing ``iscrowd``.
An empty results list is valid (AP 0 where there is GT). Non-finite keypoints in detections (JSON ``NaN``,
``Infinity``) are accepted and count as missed keypoints (see :mod:`bench.metrics.coco`); in the GT they are
refused, and so is a non-finite score.
"""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path
from typing import Any, Callable

import numpy as np

from bench.core.errors import DatasetError
from bench.metrics.coco import CocoKeypointDetections, CocoKeypointGT

__all__ = ["read_json", "load_coco_keypoints_gt", "load_coco_keypoint_results", "parse_coco_keypoints_gt",
           "parse_coco_keypoint_results"]

_GT_KEYS = ("id", "image_id", "category_id", "keypoints", "num_keypoints", "bbox", "iscrowd")
_RES_KEYS = ("image_id", "category_id", "keypoints", "score")


def read_json(path: str | PathLike[str]) -> Any:
    """The parsed JSON of ``path``; one DatasetError (with the line where there is one) for a file that is not
    a regular file, is over the JSON size limit, is not UTF-8 or not valid JSON (bench.core.safe_io)."""
    from bench.core import safe_io

    return safe_io.read_json(path)


def _where(what: str, i: int, records: list[Any]) -> str:
    rid = records[i].get("id") if isinstance(records[i], dict) else None
    return f"{what} {i}" + ("" if rid is None else f" (id {rid})")


def _short(v: object) -> str:
    s = json.dumps(v) if isinstance(v, (list, dict, str, int, float, bool, type(None))) else repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _column(records: list[Any], key: str, what: str, path: Path) -> list[Any]:
    try:
        return [r[key] for r in records]
    except (KeyError, TypeError, IndexError):
        pass
    for i, r in enumerate(records):
        if not isinstance(r, dict):
            raise DatasetError(f"{what} {i}: expected a JSON object, found {_short(r)}", path=path)
        if key not in r:
            raise DatasetError(f"{_where(what, i, records)}: missing key {key!r} "
                               f"(has {', '.join(map(repr, r)) or 'no keys'})", path=path)
    raise AssertionError("unreachable: the column failed but no record is bad")  # pragma: no cover


def _is_number(v: object, integer: bool) -> bool:
    if isinstance(v, bool):
        return False
    return isinstance(v, int) if integer else isinstance(v, (int, float))


def _numbers(values: list[Any], length: int | None, *, integer: bool, key: str, what: str, records: list[Any],
             path: Path, length_note: str = "") -> np.ndarray:
    """``values`` as one array: scalars ``(N,)`` when ``length`` is None, else lists ``(N, length)``."""
    kinds = "iu" if integer else "iuf"
    arr = None
    try:
        arr = np.array(values)
    except (ValueError, OverflowError):
        pass
    if arr is not None and (arr.size == 0 or arr.dtype.kind in kinds or (key == "iscrowd" and arr.dtype == bool)):
        want = (len(values),) if length is None else (len(values), length)
        if arr.shape == want or (arr.size == 0 and len(values) == 0):
            return arr.reshape(want) if arr.size == 0 else arr
    kind = "an integer" if integer else "a number"
    for i, v in enumerate(values):
        if length is None:
            if not (_is_number(v, integer) or (key == "iscrowd" and isinstance(v, bool))):
                raise DatasetError(f"{_where(what, i, records)}: {key} expected {kind}, found {_short(v)}",
                                   path=path)
            continue
        if not isinstance(v, list):
            raise DatasetError(f"{_where(what, i, records)}: {key} expected a list of {length} numbers, "
                               f"found {_short(v)}", path=path)
        if len(v) != length:
            raise DatasetError(f"{_where(what, i, records)}: {key} expected {length} numbers{length_note}, "
                               f"found {len(v)}", path=path)
        for j, x in enumerate(v):
            if not _is_number(x, integer):
                raise DatasetError(f"{_where(what, i, records)}: {key}[{j}] expected {kind}, found {_short(x)}",
                                   path=path)
    raise DatasetError(f"{what}s: {key} could not be read as {kind.split(' ', 1)[1]}s (a value out of range?)",
                       path=path)


def parse_coco_keypoints_gt(data: Any, path: str | PathLike[str] = "<memory>") -> CocoKeypointGT:
    """A parsed COCO keypoint ground-truth dict as :class:`CocoKeypointGT` (see the module doc for the rules)."""
    p = Path(path)
    if not isinstance(data, dict):
        raise DatasetError(f"expected a COCO ground-truth object with images, annotations and categories, "
                           f"found a JSON {type(data).__name__}", path=p)
    for key in ("images", "annotations", "categories"):
        if key not in data:
            raise DatasetError(f"expected a top-level {key!r} list, found keys {', '.join(map(repr, data))}", path=p)
        if not isinstance(data[key], list):
            raise DatasetError(f"{key!r}: expected a list, found {type(data[key]).__name__}", path=p)
    cats = data["categories"]
    if len(cats) != 1 or not isinstance(cats[0], dict) or "id" not in cats[0]:
        raise DatasetError(f"expected exactly one category (person keypoints) with an id, found {len(cats)} "
                           "categories", path=p)
    cat_id = cats[0]["id"]
    if not _is_number(cat_id, True):
        raise DatasetError(f"categories[0].id: expected an integer, found {_short(cat_id)}", path=p)
    images = data["images"]
    image_ids = _image_ids(_column(images, "id", "image", p), images, p)
    anns_all = data["annotations"]
    cat_col = _column(anns_all, "category_id", "annotation", p)
    anns = [a for a, c in zip(anns_all, cat_col) if c == cat_id]  # pycocotools evaluates catIds only
    names = cats[0].get("keypoints")
    if isinstance(names, list) and names:
        k, note = len(names), f" (3 x {len(names)} keypoints named in categories[0].keypoints)"
    elif anns and isinstance(anns[0], dict) and isinstance(anns[0].get("keypoints"), list) \
            and len(anns[0]["keypoints"]) % 3 == 0 and anns[0]["keypoints"]:
        k, note = len(anns[0]["keypoints"]) // 3, " (3 x K, K from the first annotation)"
    else:
        raise DatasetError("cannot tell the number of keypoints K: categories[0] has no 'keypoints' names and "
                           "the first annotation has no list of 3 x K numbers", path=p)
    cols = {key: _column(anns, key, "annotation", p) for key in _GT_KEYS}
    # area is optional: use_area=False scores sets without it (the metric refuses NaN areas otherwise).
    cols["area"] = [a.get("area", float("nan")) for a in anns]
    return _gt_arrays(image_ids, cols, anns, k, note, cat_id, p)


def _image_ids(image_col: list[Any], images: list[Any], p: Path) -> np.ndarray:
    image_ids = _numbers(image_col, None, integer=True, key="id", what="image", records=images, path=p)
    ordered = np.sort(image_ids)
    if (ordered[1:] == ordered[:-1]).any():
        raise DatasetError("an image id is listed twice in 'images'; expected unique image ids", path=p)
    return image_ids


def _gt_arrays(image_ids: np.ndarray, cols: dict[str, Any], anns: list[Any], k: int, note: str, cat_id: int,
               p: Path) -> CocoKeypointGT:
    """The checked arrays of the GT columns (``cols["keypoints"]`` a list of lists, or the fast path's array)."""
    ann_id = _numbers(cols["id"], None, integer=True, key="id", what="annotation", records=anns, path=p)
    uniq, first, counts = np.unique(ann_id, return_index=True, return_counts=True)
    if (counts > 1).any():    # pycocotools keys annotations by id: duplicates silently change what is scored
        dup = int(uniq[counts > 1][0])
        where = [i for i, v in enumerate(ann_id) if v == dup][:2]
        raise DatasetError(f"annotation id {dup} is used twice (annotations {where[0]} and {where[1]}); "
                           "expected unique annotation ids", path=p)
    image_id = _numbers(cols["image_id"], None, integer=True, key="image_id", what="annotation", records=anns,
                        path=p)
    kp = cols["keypoints"]
    if not isinstance(kp, np.ndarray):
        kp = _numbers(kp, 3 * k, integer=False, key="keypoints", what="annotation", records=anns, path=p,
                      length_note=note)
    kp = kp.astype(np.float64)
    bbox = _numbers(cols["bbox"], 4, integer=False, key="bbox", what="annotation", records=anns,
                    path=p).astype(np.float64)
    num_kp = _numbers(cols["num_keypoints"], None, integer=True, key="num_keypoints", what="annotation",
                      records=anns, path=p)
    iscrowd = _numbers(cols["iscrowd"], None, integer=True, key="iscrowd", what="annotation", records=anns,
                       path=p)
    area = _numbers(cols["area"], None, integer=False, key="area", what="annotation", records=anns,
                    path=p).astype(np.float64)

    kp = kp.reshape(len(anns), k, 3)
    bad = ~(np.isfinite(kp).all(axis=(1, 2)) & np.isfinite(bbox).all(axis=1))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise DatasetError(f"{_where('annotation', i, anns)}: expected finite keypoints and bbox in the ground "
                           "truth, found NaN or infinity", path=p)
    not_img = ~np.isin(image_id, image_ids)
    if not_img.any():
        i = int(np.flatnonzero(not_img)[0])
        raise DatasetError(f"{_where('annotation', i, anns)}: image_id {image_id[i]} is not in 'images'", path=p)
    return CocoKeypointGT(image_ids=image_ids, image_id=image_id, ann_id=ann_id, keypoints=kp, bbox=bbox,
                          area=area, iscrowd=iscrowd, num_keypoints=num_kp, category_id=int(cat_id))


def parse_coco_keypoint_results(data: Any, gt: CocoKeypointGT,
                                path: str | PathLike[str] = "<memory>") -> CocoKeypointDetections:
    """A parsed results list (``{image_id, category_id, keypoints, score}`` each) as detections for ``gt``."""
    p = Path(path)
    if not isinstance(data, list):
        hint = " (is this a ground-truth file?)" if isinstance(data, dict) and "annotations" in data else ""
        raise DatasetError(f"expected a JSON list of detections, found a JSON {type(data).__name__}{hint}", path=p)
    cols = {key: _column(data, key, "detection", p) for key in _RES_KEYS}
    in_cat = [c == gt.category_id for c in cols["category_id"]]
    records = [r for r, c in zip(data, in_cat) if c]
    first = data[0] if data else {}
    boxes = (lambda: _column(records, "bbox", "detection", p)) if first.get("bbox") not in (None, []) else None
    return _detections(cols["image_id"], data, in_cat, records, [v for v, c in zip(cols["keypoints"], in_cat) if c],
                       [v for v, c in zip(cols["score"], in_cat) if c], boxes, "segmentation" in first, gt, p)


def _detections(image_col: list[Any], data: list[Any], in_cat: list[bool], records: list[Any], kp: Any,
                score_col: list[Any], boxes: Callable[[], list[Any]] | None, first_has_mask: bool,
                gt: CocoKeypointGT, p: Path) -> CocoKeypointDetections:
    """The checked arrays of the detection columns: ``image_col`` of every detection, the rest of those in the GT's
    category (``records``); ``kp`` a list of lists or the fast path's array; ``boxes`` their bbox column, None
    when the first detection has no bbox."""
    k = gt.num_joints
    image_id = _numbers(image_col, None, integer=True, key="image_id", what="detection", records=data, path=p)
    unknown = ~np.isin(image_id, gt.image_ids)
    if unknown.any():
        i = int(np.flatnonzero(unknown)[0])
        raise DatasetError(f"detection {i}: image_id {image_id[i]} is not an image of the ground truth "
                           f"({int(unknown.sum())} detections are on unknown images)", path=p)
    cat = np.array(in_cat, dtype=bool)
    if not isinstance(kp, np.ndarray):
        kp = _numbers(kp, 3 * k, integer=False, key="keypoints", what="detection", records=records, path=p,
                      length_note=f" (3 x {k} keypoints of the GT)")
    score = _numbers(score_col, None, integer=False, key="score", what="detection", records=records,
                     path=p).astype(np.float64)
    if not np.isfinite(score).all():
        i = int(np.flatnonzero(~np.isfinite(score))[0])
        raise DatasetError(f"{_where('detection', i, records)}: score expected a finite number, found {score[i]}",
                           path=p)
    area = None
    if boxes is not None:
        # loadRes takes its bbox branch for every result when the first one has a bbox: area = w * h.
        box = _numbers(boxes(), 4, integer=False, key="bbox", what="detection", records=records,
                       path=p).astype(np.float64)
        area = box[:, 2] * box[:, 3] if len(records) else np.zeros(0)
    elif first_has_mask:
        raise DatasetError("the first detection has 'segmentation' but no 'bbox': pycocotools would then take "
                           "every detection's area from its mask, which this reader does not decode; drop "
                           "'segmentation' or add 'bbox'", path=p)
    return CocoKeypointDetections(image_id=image_id[cat], keypoints=kp.astype(np.float64).reshape(len(records), k, 3),
                                  score=score, area=area)


def _fast_gt(raw: bytes, p: Path) -> CocoKeypointGT | None:
    from bench.io import coco_fast

    cols = coco_fast.gt_columns(raw)
    if cols is None:
        return None
    cat = cols["category"]
    try:
        image_ids = _image_ids(cols["image_ids"], [], p)
        return _gt_arrays(image_ids, cols, cols["records"], len(cat["keypoints"]), "", cat["id"], p)
    except DatasetError:
        return None       # the dict path names what is wrong


def _fast_results(raw: bytes, gt: CocoKeypointGT, p: Path) -> CocoKeypointDetections | None:
    from bench.io import coco_fast

    cols = coco_fast.result_columns(raw, gt.category_id, gt.num_joints)
    if cols is None:
        return None
    try:
        boxes = cols["bbox"]
        return _detections(cols["image_id"], [], cols["in_category"], cols["records"], cols["keypoints"],
                           cols["score"], None if boxes is None else (lambda: boxes), False, gt, p)
    except DatasetError:
        return None


def load_coco_keypoints_gt(path: str | PathLike[str]) -> CocoKeypointGT:
    """Read a COCO keypoint ground-truth json (``person_keypoints_val2017.json`` layout)."""
    from bench.core import safe_io

    raw = safe_io.read_bytes(path, kind="json")
    fast = _fast_gt(raw, Path(path))
    return fast if fast is not None else parse_coco_keypoints_gt(safe_io.parse_json(raw, path), path)


def load_coco_keypoint_results(path: str | PathLike[str], gt: CocoKeypointGT) -> CocoKeypointDetections:
    """Read a COCO keypoint results json (a list of ``{image_id, category_id, keypoints, score}``) for ``gt``."""
    from bench.core import safe_io

    raw = safe_io.read_bytes(path, kind="json")
    fast = _fast_results(raw, gt, Path(path))
    return fast if fast is not None else parse_coco_keypoint_results(safe_io.parse_json(raw, path), gt, path)

