"""COCO person keypoints (Lin et al., ECCV 2014): one Episode per image, in the layout pycocotools reads.

On disk (``<root>``), either the official layout::

    annotations/person_keypoints_val2017.json   standard COCO keypoint json (info, licenses, categories,
                                                images, annotations)
    val2017/<file_name>                         the images named by images[i].file_name

or, as in the shipped sample (mmpose's ``tests/data/coco``), one ``*.json`` with the images beside it.
``ann_file=`` and ``image_dir=`` (relative to ``<root>`` or absolute) override the search.

Each annotation: ``keypoints`` 17 x [x, y, v] (v: 0 not labelled, 1 labelled but not visible, 2 visible),
``num_keypoints``, ``bbox`` [x, y, w, h], ``area`` (segment area), ``iscrowd``, ``image_id``, ``category_id``,
``id``. The annotation arrays are parsed by :func:`bench.io.coco_json.parse_coco_keypoints_gt`, the same reader
the OKS metric uses, so the episodes and :meth:`COCOKeypoints.ground_truth` cannot disagree.

After loading, per image (``P`` persons of that image, in file order; ``T = 1``)::

    joints2d (1, P, 17, 3)   x, y in pixels (COCO's own coordinates, unchanged), v in {0, 1, 2}
    boxes    (1, P, 4)       x, y, w, h pixels
    meta     image_id, file_name, width, height, ann_ids (P,), area (P,) px² (NaN if absent),
             iscrowd (P,) bool, num_keypoints (P,) as stored (pycocotools ignores a person by this field)
    frames   lazy reader of the one image: frames() -> (1, H, W, 3) uint8 BGR

Images without people are episodes with ``P = 0`` (COCO AP averages over every image). ``fps`` is 0: a still
image has no time axis. The revision hashes the annotation file (which names every image), not the image
bytes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from bench.datasets.base import Dataset, SplitProtocol, single_split
from bench.datasets.frames import ImageFrames, iter_frames, write_image
from bench.core.errors import ConfigError, DatasetError
from bench.io.coco_json import parse_coco_keypoints_gt, read_json
from bench.metrics.coco import CocoKeypointGT
from bench.geometry.skeletons import COCO17
from bench.core.types import Episode

__all__ = ["COCOKeypoints", "write", "parse_images"]


def _resolve(root: Path, p: str | os.PathLike[str] | None) -> Path | None:
    if p is None:
        return None
    q = Path(p)
    return q if q.is_absolute() else root / q


def parse_images(data: Mapping[str, Any], path: Path, extra: Sequence[str] = ()) -> list[dict[str, Any]]:
    """``data["images"]`` checked: each an object with an integer ``id``, a ``file_name`` and, when present,
    positive integer ``width`` / ``height``; keys in ``extra`` are required too. Ids must be unique."""
    images = data.get("images")
    if not isinstance(images, list):
        raise DatasetError(f"expected a top-level 'images' list, found {type(images).__name__}", path=path)
    seen: set[int] = set()
    for i, im in enumerate(images):
        if not isinstance(im, dict):
            raise DatasetError(f"images[{i}]: expected a JSON object, found {type(im).__name__}", path=path)
        for key in ("id", "file_name", *extra):
            if key not in im:
                raise DatasetError(f"images[{i}]: missing key {key!r} (has {', '.join(map(repr, im))})", path=path)
        iid = im["id"]
        if not isinstance(iid, int) or isinstance(iid, bool):
            raise DatasetError(f"images[{i}]: id expected an integer, found {iid!r}", path=path)
        if iid in seen:
            raise DatasetError(f"images[{i}]: duplicate image id {iid}", path=path)
        seen.add(iid)
        if not isinstance(im["file_name"], str) or not im["file_name"]:
            raise DatasetError(f"images[{i}] (id {iid}): file_name expected a non-empty string, found "
                               f"{im['file_name']!r}", path=path)
        for key in ("width", "height"):
            v = im.get(key)
            if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v <= 0):
                raise DatasetError(f"images[{i}] (id {iid}): {key} expected a positive integer, found {v!r}",
                                   path=path)
    return images


def check_visibility(kp: np.ndarray, allowed: tuple[int, ...], path: Path, ann_ids: np.ndarray) -> None:
    """Refuse visibility flags outside ``allowed``; ``kp (N, K, 3)``."""
    v = kp[..., 2]
    bad = ~np.isin(v, allowed)
    if bad.any():
        n, k = np.argwhere(bad)[0]
        raise DatasetError(f"annotation {int(n)} (id {int(ann_ids[n])}): keypoint {int(k)} visibility expected one "
                           f"of {', '.join(map(str, allowed))}, found {v[n, k]:g}", path=path)


def check_names(data: Mapping[str, Any], names: tuple[str, ...], path: Path, hint: str = "") -> None:
    """When ``categories[0].keypoints`` names joints, they must be ``names`` in order."""
    cats = data.get("categories")
    if not (isinstance(cats, list) and cats and isinstance(cats[0], dict)):
        return  # the annotation parser reports a missing or malformed category
    found = cats[0].get("keypoints")
    if isinstance(found, list) and found and tuple(found) != names:
        diff = next((i for i, (a, b) in enumerate(zip(found, names)) if a != b), min(len(found), len(names)))
        got = found[diff] if diff < len(found) else "<end>"
        want = names[diff] if diff < len(names) else "<end>"
        raise DatasetError(f"categories[0].keypoints: expected the {len(names)} names {names[0]}, ..., "
                           f"{names[-1]}; keypoint {diff} is {got!r}, expected {want!r}{hint}", path=path)


class COCOKeypoints(Dataset):
    """COCO person keypoints, one episode per image (real; annotations CC BY 4.0, images per-image Flickr licences)."""

    name = "coco"
    tasks = ("keypoints2d",)
    description = "COCO person keypoints, one episode per image (COCO-17, pixels)"

    def __init__(self, root: str | os.PathLike[str] | None = None, *, ann_file: str | os.PathLike[str] | None = None,
                 image_dir: str | os.PathLike[str] | None = None):
        super().__init__(root)
        self.ann_file = _resolve(self.root, ann_file)
        self.image_dir = _resolve(self.root, image_dir)
        self._gt: CocoKeypointGT | None = None

    def _find_ann(self) -> Path:
        if self.ann_file is not None:
            if not self.ann_file.is_file():
                raise DatasetError("annotation file not found", path=self.ann_file)
            return self.ann_file
        official = self.root / "annotations" / "person_keypoints_val2017.json"
        if official.is_file():
            return official
        for folder, pattern in ((self.root / "annotations", "person_keypoints_*.json"), (self.root, "*.json")):
            found = sorted(folder.glob(pattern)) if folder.is_dir() else []
            if len(found) == 1:
                return found[0]
            if len(found) > 1:
                raise DatasetError(f"found {len(found)} annotation files ({', '.join(p.name for p in found)}); "
                                   "pass ann_file= to pick one", path=folder)
        raise DatasetError("expected annotations/person_keypoints_val2017.json or one *.json keypoint file",
                           path=self.root)

    def _load(self) -> list[Episode]:
        ann_path = self._read(self._find_ann())
        data = read_json(ann_path)
        check_names(data, COCO17.joints, ann_path, hint=" (a PoseTrack file? use the posetrack18 adapter)")
        gt = parse_coco_keypoints_gt(data, ann_path)
        if gt.num_joints != 17:
            raise DatasetError(f"expected 17 COCO keypoints per person, found {gt.num_joints}", path=ann_path)
        check_visibility(gt.keypoints, (0, 1, 2), ann_path, gt.ann_id)
        self._gt = gt
        images = parse_images(data, ann_path)
        if self.image_dir is not None:
            image_dir = self.image_dir
        elif ann_path.parent.name == "annotations" and ann_path.stem.startswith("person_keypoints_") \
                and (self.root / ann_path.stem.removeprefix("person_keypoints_")).is_dir():
            image_dir = self.root / ann_path.stem.removeprefix("person_keypoints_")   # val2017/, train2017/
        else:
            image_dir = ann_path.parent

        rows: dict[int, list[int]] = {int(im["id"]): [] for im in images}
        for n, iid in enumerate(gt.image_id.tolist()):
            rows[int(iid)].append(n)   # parse_coco_keypoints_gt already refused unknown image ids

        episodes = []
        for im in images:
            iid = int(im["id"])
            file = image_dir / im["file_name"]
            if not file.is_file():
                raise DatasetError(f"image file of image id {iid} not found (images[].file_name "
                                   f"{im['file_name']!r} in {ann_path.name}, looked in {image_dir})", path=file)
            idx = np.asarray(rows[iid], dtype=np.int64)
            size = (im["height"], im["width"]) if "height" in im and "width" in im else None
            episodes.append(Episode(
                id=str(iid), dataset=self.name, subject="", fps=0.0, skeleton=COCO17,
                joints2d=gt.keypoints[idx][None],                       # (1, P, 17, 3) px, v in {0, 1, 2}
                boxes=gt.bbox[idx][None],                               # (1, P, 4) xywh px
                frames=ImageFrames([file], [size]),
                meta={"image_id": iid, "file_name": im["file_name"], "width": im.get("width"),
                      "height": im.get("height"), "ann_ids": gt.ann_id[idx], "area": gt.area[idx],
                      "iscrowd": gt.iscrowd[idx], "num_keypoints": gt.num_keypoints[idx]},
            ))
        return episodes

    def ground_truth(self) -> CocoKeypointGT:
        """The parsed annotation file as the OKS metric takes it (pycocotools order and rules)."""
        self.episodes()
        assert self._gt is not None  # set by _load, which episodes() has run on this instance
        return self._gt

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        return {"val": single_split("val", "every image is a test image (COCO val2017 is the evaluation set; "
                                           "no training)", lambda eps: ([], list(eps)))}


def _person_boxes(j: np.ndarray) -> np.ndarray:
    """``(P, 4)`` xywh extent of each person's labelled keypoints ``j (P, K, 3)``; NaN where none."""
    out = np.full((j.shape[0], 4), np.nan)
    for p in range(j.shape[0]):
        lab = (j[p, :, 2] > 0) & np.isfinite(j[p, :, :2]).all(-1)
        if lab.any():
            lo, hi = j[p, lab, :2].min(0), j[p, lab, :2].max(0)
            out[p] = [lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]]
    return out


def write(episodes: Sequence[Episode], root: Path, *, ann_file: str = "annotations/person_keypoints_val2017.json",
          image_dir: str = "val2017", jpeg_quality: int = 95) -> None:
    """Write COCO-17 episodes (``joints2d (1, P, 17, 3)``, one image each) as a COCO keypoint set under ``root``.

    The image is the episode's first frame, written as ``<image_dir>/<file_name>`` (``meta["file_name"]`` or
    ``<image_id:012d>.jpg``); ``meta`` image_id, area, iscrowd are kept where present, else image ids count
    from 1, area = box w x h, iscrowd = 0. Boxes default to the labelled keypoints' extent. Persons whose
    keypoints are all NaN (padding) are not written. ``COCOKeypoints(root).episodes()`` reads the set back.
    """
    root = Path(root)
    names = list(COCO17.joints)
    images, anns = [], []
    next_ann = 1
    for i, ep in enumerate(episodes):
        if ep.skeleton.num_joints != 17 or ep.joints2d is None or ep.joints2d.shape[0] != 1:
            shape = None if ep.joints2d is None else ep.joints2d.shape
            raise ConfigError(f"episode {ep.id!r}: COCO needs joints2d of shape (1, P, 17, 3), got {shape}")
        if ep.frames is None:
            raise ConfigError(f"episode {ep.id!r} has no frames; a COCO set needs each image")
        iid = int(ep.meta.get("image_id", i + 1))                      # type: ignore[arg-type]
        file_name = str(ep.meta.get("file_name", f"{iid:012d}.jpg"))
        img = next(iter_frames(ep.frames, f"episode {ep.id!r}"))
        write_image(root / image_dir / file_name, img, jpeg_quality)
        images.append({"id": iid, "file_name": file_name, "width": int(img.shape[1]), "height": int(img.shape[0])})
        j = np.asarray(ep.joints2d[0], dtype=np.float64)                # (P, 17, 3)
        boxes = _person_boxes(j) if ep.boxes is None else np.asarray(ep.boxes[0], dtype=np.float64)
        present = np.isfinite(j[..., :2]).any(-1).any(-1)
        area = ep.meta.get("area")
        iscrowd = ep.meta.get("iscrowd")
        for p in np.flatnonzero(present):
            kp = np.nan_to_num(j[p], nan=0.0)
            box = np.nan_to_num(boxes[p], nan=0.0)
            a = float(np.asarray(area)[p]) if area is not None and np.isfinite(np.asarray(area)[p]) \
                else float(box[2] * box[3])
            anns.append({"id": next_ann, "image_id": iid, "category_id": 1, "keypoints": kp.reshape(-1).tolist(),
                         "num_keypoints": int((kp[:, 2] > 0).sum()), "bbox": box.tolist(), "area": a,
                         "iscrowd": int(bool(np.asarray(iscrowd)[p])) if iscrowd is not None else 0,
                         "segmentation": []})
            next_ann += 1
    data = {"info": {"description": "written by bench.datasets.coco.write"}, "licenses": [],
            "categories": [{"supercategory": "person", "id": 1, "name": "person", "keypoints": names,
                            "skeleton": [[a + 1, b + 1] for a, b in COCO17.edges]}],
            "images": images, "annotations": anns}
    out = root / ann_file
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=1))
