"""PoseTrack 2018 GT and prediction folders (one COCO-style JSON per sequence) -> :class:`PTFrame` sequences.

Read as poseval's ``load_data_dir`` (via ``convert.Video.from_new`` / ``to_old``) reads them:

- ``GT_DIR/*.json`` are the sequences (sorted by name); each needs ``PRED_DIR/<same name>``: a missing one is an
  error, as in poseval (``IOError('Prediction file ... does not exist')``). Prediction files with no GT file
  are not read.
- Each file: ``categories`` with one ``person`` category whose ``keypoints`` name 15 or 17 joints including
  poseval's 15 (joints are taken by name; ears are dropped); ``images`` (each with an integer ``id``);
  ``annotations`` with ``image_id``, ``track_id`` (integer below 10000, poseval's ``MAX_TRACK_ID``) and
  ``keypoints`` (3 numbers per category joint). A keypoint is absent only as ``[0, 0, 0]``.
- GT annotations need ``bbox_head`` ``[x, y, w, h]`` (poseval's head size; it fails without one). GT images
  may carry ``ignore_regions_x`` / ``ignore_regions_y``. Prediction joint scores come from ``scores`` (one per
  category joint; an empty or missing list gives poseval's -9999).
- Frames are paired by position (poseval's rule): the prediction file must list as many images as the GT file
  (poseval raises otherwise), and here also the same image ``id`` at each position, so that a reordered file is
  refused instead of being scored against the wrong frames. Track ids must be unique within a frame.

Every bad file is one :class:`DatasetError` naming the file and the key (annotation index and id).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from bench.core.errors import DatasetError
from bench.core.safe_io import read_json
from bench.metrics.posetrack_eval import JOINTS, MIN_SCORE, PTFrame, head_size

__all__ = ["read_posetrack_dirs", "read_sequence", "ignore_regions", "json_numbers", "json_int"]

MAX_TRACK_ID = 10000


def _short(v: Any) -> str:
    s = json.dumps(v) if isinstance(v, (list, dict, str, int, float, bool, type(None))) else repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def json_numbers(v: Any, n: int | None, what: str, path: Path) -> np.ndarray:
    """``v`` as a float array of ``n`` finite numbers (any length for None), or a DatasetError naming ``what``."""
    if not isinstance(v, list) or (n is not None and len(v) != n):
        found = f"{len(v)} values" if isinstance(v, list) else _short(v)
        count = "" if n is None else f"{n} "
        raise DatasetError(f"{what}: expected a list of {count}numbers, found {found}", path=path)
    bad = next((i for i, x in enumerate(v) if not _is_num(x)), None)
    if bad is not None:
        raise DatasetError(f"{what}: expected numbers, found {_short(v[bad])} at index {bad}", path=path)
    arr = np.asarray(v, dtype=np.float64)
    if not np.isfinite(arr).all():
        raise DatasetError(f"{what}: expected finite numbers, found NaN or infinity", path=path)
    return arr


def json_int(v: Any, what: str, path: Path) -> int:
    """``v`` if it is a JSON integer, else a DatasetError naming ``what``."""
    if not isinstance(v, int) or isinstance(v, bool):
        raise DatasetError(f"{what}: expected an integer, found {_short(v)}", path=path)
    return v


def _joint_table(data: dict, path: Path) -> np.ndarray:
    """``convert.Video.from_new``'s conversion table: file joint index -> poseval index (-1: not evaluated)."""
    cats = data.get("categories")
    if not isinstance(cats, list) or len(cats) != 1 or not isinstance(cats[0], dict):
        raise DatasetError(f"'categories': expected a list of one category (person), found {_short(cats)}",
                           path=path)
    if cats[0].get("name") != "person":
        raise DatasetError(f"'categories'[0].name: expected 'person', found {_short(cats[0].get('name'))}", path=path)
    names = cats[0].get("keypoints")
    if not isinstance(names, list) or len(names) not in (15, 17) or not all(isinstance(n, str) for n in names):
        raise DatasetError(f"'categories'[0].keypoints: expected 15 or 17 joint names, found {_short(names)}",
                           path=path)
    missing = [j for j in JOINTS if j not in names]
    if missing:
        raise DatasetError(f"'categories'[0].keypoints: joint {missing[0]!r} not found (poseval needs "
                           f"{', '.join(JOINTS)})", path=path)
    return np.array([JOINTS.index(n) if n in JOINTS else -1 for n in names])


def ignore_regions(im: Any, what: str, path: Path, *, poseval: bool) -> tuple[np.ndarray, ...]:
    """An image's ignore polygons ``ignore_regions_x`` / ``ignore_regions_y``, each ``(K, 2)`` pixels.

    ``poseval``: as poseval reads them (``Image.from_new`` takes them only when both keys are there; a polygon of
    1 or 2 points is refused, as poseval's shapely refuses it). Otherwise (the dataset adapter) one key without
    the other is an error and a polygon of any size is kept.
    """
    xs, ys = im.get("ignore_regions_x"), im.get("ignore_regions_y")
    if (xs is None and ys is None) or (poseval and (xs is None or ys is None)):
        return ()
    if not (isinstance(xs, list) and isinstance(ys, list) and len(xs) == len(ys)):
        raise DatasetError(f"{what}: ignore_regions_x and ignore_regions_y: expected lists of the same number of "
                           "polygons", path=path)
    out = []
    for k, (x, y) in enumerate(zip(xs, ys)):
        if not isinstance(x, list) or not isinstance(y, list) or len(x) != len(y):
            raise DatasetError(f"{what}: ignore region {k} expected equal-length lists of x and y", path=path)
        if poseval and 0 < len(x) < 3:
            raise DatasetError(f"{what}: ignore region {k} has {len(x)} points; a polygon needs 3 (poseval's "
                               "shapely refuses it)", path=path)
        out.append(np.stack([json_numbers(x, len(x), f"{what}: ignore_regions_x[{k}]", path),
                             json_numbers(y, len(y), f"{what}: ignore_regions_y[{k}]", path)], axis=1))  # (K, 2)
    return tuple(out)


def read_sequence(path: Path, *, gt: bool) -> tuple[list[int], list[dict[str, np.ndarray]]]:
    """One sequence file -> (image ids in file order, per image the persons' arrays in poseval's joint order)."""
    data = read_json(path)
    if not isinstance(data, dict):
        raise DatasetError(f"expected a PoseTrack18 object with categories, images and annotations, found a JSON "
                           f"{type(data).__name__}", path=path)
    if "annolist" in data:
        raise DatasetError("this is the PoseTrack17 'annolist' layout; convert it to the 2018 layout "
                           "(poseval.convert) first", path=path)
    table = _joint_table(data, path)
    n_file = len(table)
    images = data.get("images")
    if not isinstance(images, list):
        raise DatasetError(f"'images': expected a list, found {_short(images)}", path=path)
    ids: list[int] = []
    index: dict[int, int] = {}
    frames: list[dict[str, Any]] = []
    for i, im in enumerate(images):
        if not isinstance(im, dict):
            raise DatasetError(f"images[{i}]: expected a JSON object, found {_short(im)}", path=path)
        if "id" not in im:
            raise DatasetError(f"images[{i}]: missing key 'id'", path=path)
        iid = json_int(im["id"], f"images[{i}]: id", path)
        if iid in index:
            raise DatasetError(f"images[{i}]: id {iid} is listed twice", path=path)
        index[iid] = i
        ids.append(iid)
        frames.append({"xy": [], "head": [], "ids": [], "scores": [],
                       "ignore": ignore_regions(im, f"images[{i}] (id {iid})", path, poseval=True) if gt else ()})
    anns = data.get("annotations", [])
    if not isinstance(anns, list):
        raise DatasetError(f"'annotations': expected a list, found {_short(anns)}", path=path)
    sel = table >= 0
    dest = table[sel]
    for i, a in enumerate(anns):
        if not isinstance(a, dict):
            raise DatasetError(f"annotations[{i}]: expected a JSON object, found {_short(a)}", path=path)
        what = f"annotations[{i}]" + (f" (id {_short(a['id'])})" if "id" in a else "")
        for key in ("image_id", "track_id", "keypoints") + (("bbox_head",) if gt else ()):
            if key not in a:
                raise DatasetError(f"{what}: missing key {key!r}", path=path)
        iid = json_int(a["image_id"], f"{what}: image_id", path)
        if iid not in index:
            raise DatasetError(f"{what}: image_id {iid} is not in 'images'", path=path)
        track = json_int(a["track_id"], f"{what}: track_id", path)
        if track >= MAX_TRACK_ID:
            raise DatasetError(f"{what}: track_id expected below {MAX_TRACK_ID} (poseval's MAX_TRACK_ID), found "
                               f"{track}", path=path)
        kp = json_numbers(a["keypoints"], 3 * n_file, f"{what}: keypoints ({n_file} x [x, y, v])", path)
        kp = kp.reshape(n_file, 3)
        xy = np.full((len(JOINTS), 2), np.nan)
        k = kp[sel]
        present = ~((k[:, 0] == 0) & (k[:, 1] == 0) & (k[:, 2] == 0))
        xy[dest[present]] = k[present, :2]
        fr = frames[index[iid]]
        if track in fr["ids"]:
            raise DatasetError(f"{what}: track_id {track} appears twice in image {iid}", path=path)
        fr["ids"].append(track)
        fr["xy"].append(xy)
        if gt:
            box = json_numbers(a["bbox_head"], 4, f"{what}: bbox_head [x, y, w, h]", path)
            fr["head"].append(head_size(box)[0])
        else:
            sc = np.full(len(JOINTS), MIN_SCORE)
            raw = a.get("scores")
            if raw not in (None, []):
                s = json_numbers(raw, n_file, f"{what}: scores (one per keypoint)", path)
                sc[dest] = s[sel]
            fr["scores"].append(sc)
    out = []
    for fr in frames:
        n = len(fr["ids"])
        out.append({"xy": np.array(fr["xy"]).reshape(n, len(JOINTS), 2), "ids": np.array(fr["ids"], np.int64),
                    "head": np.array(fr["head"], np.float64), "ignore": fr["ignore"],
                    "scores": np.array(fr["scores"], np.float64).reshape(n, len(JOINTS)) if not gt else None})
    return ids, out


def read_posetrack_dirs(gt_dir: Path, pred_dir: Path) -> dict[str, list[PTFrame]]:
    """``{sequence file stem: frames}`` of a PoseTrack18 GT folder and the prediction folder beside it."""
    gt_dir, pred_dir = Path(gt_dir), Path(pred_dir)
    for p, what in ((gt_dir, "GT"), (pred_dir, "prediction")):
        if not p.is_dir():
            raise DatasetError(f"expected the {what} folder of per-sequence PoseTrack18 JSON files", path=p)
    files = sorted(gt_dir.glob("*.json"))
    if not files:
        raise DatasetError("expected per-sequence *.json GT files, found none", path=gt_dir)
    out: dict[str, list[PTFrame]] = {}
    for g in files:
        pred = pred_dir / g.name
        if not pred.exists():
            raise DatasetError(f"prediction file for GT sequence {g.name} not found (poseval stops there too: every "
                               "GT sequence needs a prediction file of the same name)", path=pred)
        gids, gfr = read_sequence(g, gt=True)
        pids, pfr = read_sequence(pred, gt=False)
        if len(pids) != len(gids):
            raise DatasetError(f"{len(pids)} prediction frames for the {len(gids)} GT frames of {g.name} (poseval "
                               "pairs frames by position)", path=pred)
        bad = next((i for i, (a, b) in enumerate(zip(gids, pids)) if a != b), None)
        if bad is not None:
            raise DatasetError(f"images[{bad}]: id {pids[bad]} where the GT file has {gids[bad]} (frames are paired "
                               "by position; list the GT's images in the GT's order)", path=pred)
        out[g.stem] = [PTFrame(gt_xy=a["xy"], gt_head=a["head"], gt_ids=a["ids"], pr_xy=b["xy"],
                               pr_scores=b["scores"], pr_ids=b["ids"], ignore=a["ignore"])
                       for a, b in zip(gfr, pfr)]
    return out
