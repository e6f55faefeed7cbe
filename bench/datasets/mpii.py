"""MPII Human Pose (Andriluka et al., CVPR 2014) in the HRNet / mmpose JSON conversion: one Episode per image.

On disk (``<root>``), either mmpose's layout::

    annotations/mpii_val.json   a JSON list, one object per person:
                                {"image": "005808361.jpg", "center": [x, y], "scale": s,
                                 "joints": 16 x [x, y], "joints_vis": 16 x {0, 1}}
    images/<image>

or, as in the shipped sample (mmpose's ``tests/data/mpii``), one ``*.json`` with the images beside it.
``ann_file=`` and ``image_dir=`` override the search.

Conversions at load (once):

- **MATLAB 1-based → 0-based pixels**: ``joints`` and ``center`` come from the MATLAB release and are 1-based;
  1 is subtracted from both (as HRNet's and mmpose 0.x's loaders do), so a joint at file value (1, 1) is at
  pixel (0, 0) here. :func:`write` adds the 1 back.
- ``joints_vis`` becomes the visibility ``v``: 1 = annotated, 0 = not annotated. The conversion dropped MPII's
  own ``is_visible`` flag, so ``v = 1`` means "annotated", not "seen" (COCO's 2 never occurs). A joint with
  ``joints_vis = 0`` (stored as [-1, -1]) is (0, 0, 0), COCO's convention for an unlabelled keypoint.
- **Person box** ``boxes (1, P, 4)`` = a square of side ``scale x 200`` px centred on the (0-based) ``center``:
  MPII's ``scale`` is the person height relative to 200 px. mmpose first moves the centre down by
  ``15 x scale`` px (``center_y += 15 / 200 * scale_px``, "to avoid cropping limbs") and HRNet then enlarges the
  box by 1.25; ``mmpose_center_shift=True`` applies the shift, the default keeps the annotated centre.

MPII16 joint order (:data:`bench.geometry.skeletons.MPII16`): r_ankle, r_knee, r_hip, l_hip, l_knee, l_ankle, pelvis,
thorax, upper_neck, head_top, r_wrist, r_elbow, r_shoulder, l_shoulder, l_elbow, l_wrist.

After loading, per image (``P`` persons of that image in file order, ``T = 1``, ``fps`` 0)::

    joints2d (1, P, 16, 3)   x, y 0-based pixels, v in {0, 1}
    boxes    (1, P, 4)       x, y, w, h pixels (NaN where the file's centre is -1, i.e. unknown)
    head_boxes None          (the JSON conversion has none; see below)
    meta     image, center (P, 2) 0-based px (unshifted), scale (P,) in 200-px units, person_index (P,) the
             persons' positions in the file, head_size_source (a sentence)

**Head boxes**: the JSON conversion has none; the official ones are in the separate ground-truth file
``mpii_gt_val.mat`` (or ``gt_valid.mat``) that HRNet and MMPose evaluate against. When one lies beside the
annotation file (or in the root), the adapter reads it (:func:`bench.io.mpii_mat.read_mpii_gt`), checks that its
first persons are the JSON's persons in file order (joints within 1 px, the same annotated joints) and attaches
``Episode.head_boxes (1, P, 4)`` (x, y, w, h, 0-based px): PCKh then uses the official head size, 0.6 x the box
diagonal. Without it, ``head_boxes`` is None and PCKh falls back to the calibrated substitute
(:data:`bench.metrics.pck.SEGMENT_TO_HEAD_SIZE` x the head_top – upper_neck segment); ``meta["head_size_source"]``
says which, and so does every row.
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
from bench.io.coco_json import read_json
from bench.geometry.skeletons import MPII16
from bench.core.types import Episode

__all__ = ["MPII", "write", "PIXEL_STD", "HEAD_SIZE_SOURCE", "GT_MAT_NAMES"]

PIXEL_STD = 200.0          # MPII's scale unit: scale = person height / 200 px
HEAD_SIZE_SOURCE = ("none: the HRNet/mmpose JSON has no head boxes and no mpii_gt_val.mat lies beside it; PCKh "
                    "uses the calibrated substitute (0.75 x the head_top - upper_neck segment)")
OFFICIAL_HEAD_SIZE_SOURCE = "the official head boxes of {name} (0.6 x the box diagonal)"
GT_MAT_NAMES = ("mpii_gt_val.mat", "gt_valid.mat")
_KEYS = ("image", "center", "scale", "joints", "joints_vis")


def _numbers(v: Any, shape: tuple[int, ...], what: str, path: Path) -> np.ndarray:
    try:
        arr = np.asarray(v)
    except (TypeError, ValueError):   # ragged lists
        arr = None
    if arr is None or arr.dtype.kind not in "iuf" or arr.shape != shape:
        found = "non-numbers" if arr is None or arr.dtype.kind not in "iuf" else f"shape {arr.shape}"
        raise DatasetError(f"{what}: expected {' x '.join(map(str, shape)) or 'one'} number(s), found {found} "
                           f"({json.dumps(v)[:60]})", path=path)
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise DatasetError(f"{what}: expected finite numbers, found NaN or infinity", path=path)
    return arr


def _person(i: int, rec: Any, path: Path) -> tuple[str, np.ndarray, np.ndarray, float]:
    """One person: (image, joints (16, 3) 0-based px + v, center (2,) 0-based px, scale)."""
    if not isinstance(rec, dict):
        raise DatasetError(f"person {i}: expected a JSON object, found {type(rec).__name__}", path=path)
    missing = [k for k in _KEYS if k not in rec]
    if missing:
        raise DatasetError(f"person {i}: missing key(s) {', '.join(map(repr, missing))} "
                           f"(has {', '.join(map(repr, rec))})", path=path)
    image = rec["image"]
    if not isinstance(image, str) or not image:
        raise DatasetError(f"person {i}: image expected a file name, found {image!r}", path=path)
    what = f"person {i} ({image})"
    joints = _numbers(rec["joints"], (16, 2), f"{what}: joints (16 MPII joints x [x, y])", path)
    vis = _numbers(rec["joints_vis"], (16,), f"{what}: joints_vis (16 flags)", path)
    if not np.isin(vis, (0, 1)).all():
        raise DatasetError(f"{what}: joints_vis expected 0 or 1, found {vis[~np.isin(vis, (0, 1))][0]:g}", path=path)
    center = _numbers(rec["center"], (2,), f"{what}: center [x, y]", path)
    scale = float(_numbers(rec["scale"], (), f"{what}: scale", path))
    if scale <= 0:
        raise DatasetError(f"{what}: scale expected a positive number (person height / 200 px), found {scale:g}",
                           path=path)
    out = np.zeros((16, 3))
    lab = vis > 0
    out[lab, :2] = joints[lab] - 1.0          # MATLAB 1-based -> 0-based pixels
    out[lab, 2] = 1.0
    c = center - 1.0 if center[0] != -1 else np.full(2, np.nan)   # -1 marks an unknown centre in the conversion
    return image, out, c, scale


class MPII(Dataset):
    """MPII Human Pose, HRNet/mmpose JSON, one episode per image (real; research only, no commercial use)."""

    name = "mpii"
    tasks = ("keypoints2d",)
    description = "MPII Human Pose (HRNet/mmpose JSON), one episode per image (MPII-16, 0-based pixels)"

    def __init__(self, root: str | os.PathLike[str] | None = None, *, ann_file: str | os.PathLike[str] | None = None,
                 image_dir: str | os.PathLike[str] | None = None, mmpose_center_shift: bool = False):
        super().__init__(root)
        self.ann_file = None if ann_file is None else (Path(ann_file) if Path(ann_file).is_absolute()
                                                       else self.root / ann_file)
        self.image_dir = None if image_dir is None else (Path(image_dir) if Path(image_dir).is_absolute()
                                                         else self.root / image_dir)
        self.mmpose_center_shift = mmpose_center_shift

    def _find_ann(self) -> Path:
        if self.ann_file is not None:
            if not self.ann_file.is_file():
                raise DatasetError("annotation file not found", path=self.ann_file)
            return self.ann_file
        official = self.root / "annotations" / "mpii_val.json"
        if official.is_file():
            return official
        found = sorted(self.root.glob("*.json"))
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            raise DatasetError(f"found {len(found)} json files ({', '.join(p.name for p in found)}); pass "
                               "ann_file= to pick one", path=self.root)
        raise DatasetError("expected annotations/mpii_val.json or one *.json in the HRNet/mmpose MPII format",
                           path=self.root)

    def _load(self) -> list[Episode]:
        path = self._read(self._find_ann())
        data = read_json(path)
        if not isinstance(data, list):
            raise DatasetError(f"expected a JSON list of persons (HRNet/mmpose MPII format), found a JSON "
                               f"{type(data).__name__}", path=path)
        if self.image_dir is not None:
            image_dir = self.image_dir
        elif path.parent.name == "annotations" and (self.root / "images").is_dir():
            image_dir = self.root / "images"
        else:
            image_dir = path.parent
        groups: dict[str, list[tuple[int, np.ndarray, np.ndarray, float]]] = {}
        for i, rec in enumerate(data):
            image, joints, center, scale = _person(i, rec, path)
            groups.setdefault(image, []).append((i, joints, center, scale))   # persons grouped by image
        heads, head_source = self._official_head_boxes(path, data)
        episodes = []
        for image, persons in groups.items():
            file = image_dir / image
            if not file.is_file():
                raise DatasetError(f"image {image!r} of person {persons[0][0]} in {path.name} not found "
                                   f"(looked in {image_dir})", path=file)
            joints = np.stack([p[1] for p in persons])                        # (P, 16, 3)
            centers = np.stack([p[2] for p in persons])                       # (P, 2) 0-based px
            scales = np.array([p[3] for p in persons])                        # (P,) x 200 px
            side = scales * PIXEL_STD
            box_c = centers.copy()
            if self.mmpose_center_shift:
                box_c[:, 1] += 15.0 * scales                                  # mmpose: center_y += 15/200 * s_px
            boxes = np.stack([box_c[:, 0] - side / 2, box_c[:, 1] - side / 2, side, side], axis=1)  # (P, 4)
            episodes.append(Episode(
                id=Path(image).stem, dataset=self.name, subject="", fps=0.0, skeleton=MPII16,
                joints2d=joints[None], boxes=boxes[None], frames=ImageFrames([file]),
                head_boxes=None if heads is None else heads[[p[0] for p in persons]][None],
                meta={"image": image, "center": centers, "scale": scales,
                      "person_index": np.array([p[0] for p in persons]),
                      "head_size_source": head_source, "center_shift": self.mmpose_center_shift},
            ))
        return episodes

    def _official_head_boxes(self, ann: Path, data: list) -> tuple[np.ndarray | None, str]:
        """``(N, 4)`` x, y, w, h 0-based head boxes of the JSON's ``N`` persons from the official ground-truth
        .mat beside the annotations, or (None, the substitute's note) where there is none."""
        from bench.io.mpii_mat import read_mpii_gt

        found = [d / name for d in dict.fromkeys((ann.parent, self.root, self.root / "annotations"))
                 for name in GT_MAT_NAMES if (d / name).exists()]
        if not found:
            return None, HEAD_SIZE_SOURCE
        mat = self._read(found[0])
        gt = read_mpii_gt(mat)
        if gt.num_persons < len(data):
            raise DatasetError(f"holds {gt.num_persons} persons, the annotations {len(data)}; expected the ground "
                               f"truth of every annotated person, in the same order", path=mat)
        for i, rec in enumerate(data):       # the persons must be the same, in the same order
            vis = np.asarray(rec["joints_vis"]) > 0
            joints = np.asarray(rec["joints"], dtype=np.float64)
            same = (vis == ~gt.missing[i]).all() and np.allclose(joints[vis], gt.joints[i][vis], atol=1.0)
            if not same:
                raise DatasetError(f"person {i} does not match person {i} of {ann.name} (joints or annotated "
                                   "joints differ): the .mat must list the annotations' persons in their order",
                                   path=mat)
        corners = gt.head_boxes[: len(data)] - 1.0          # MATLAB 1-based -> 0-based
        boxes = np.concatenate([corners[:, 0], corners[:, 1] - corners[:, 0]], axis=1)
        return boxes, OFFICIAL_HEAD_SIZE_SOURCE.format(name=mat.name)

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        return {"val": single_split("val", "every image is a test image (the mmpose MPII validation list; "
                                           "no training)", lambda eps: ([], list(eps)))}


def write(episodes: Sequence[Episode], root: Path, *, ann_file: str = "annotations/mpii_val.json",
          image_dir: str = "images", jpeg_quality: int = 95) -> None:
    """Write MPII16 episodes (``joints2d (1, P, 16, 3)``, 0-based px) in the HRNet/mmpose JSON layout.

    Adds MATLAB's 1 back to joints and centre; a joint with ``v = 0`` is written as [-1, -1] with
    ``joints_vis = 0``. ``meta["center"]`` / ``meta["scale"]`` are kept where present, else taken from the box
    (centre, and the longer side / 200). The image (first frame) goes to ``<image_dir>/<meta image or id.jpg>``.
    """
    root = Path(root)
    records = []
    for ep in episodes:
        if ep.skeleton.num_joints != 16 or ep.joints2d is None or ep.joints2d.shape[0] != 1:
            shape = None if ep.joints2d is None else ep.joints2d.shape
            raise ConfigError(f"episode {ep.id!r}: MPII needs joints2d of shape (1, P, 16, 3), got {shape}")
        if ep.frames is None:
            raise ConfigError(f"episode {ep.id!r} has no frames; the MPII layout needs each image")
        image = str(ep.meta.get("image", f"{ep.id}.jpg"))
        write_image(root / image_dir / image, next(iter_frames(ep.frames, f"episode {ep.id!r}")), jpeg_quality)
        j = np.asarray(ep.joints2d[0], dtype=np.float64)                     # (P, 16, 3)
        centers = ep.meta.get("center")
        scales = ep.meta.get("scale")
        for p in range(j.shape[0]):
            if centers is not None and scales is not None:
                c, s = np.asarray(centers, dtype=np.float64)[p], float(np.asarray(scales)[p])
            elif ep.boxes is not None:
                x, y, w, h = np.asarray(ep.boxes[0, p], dtype=np.float64)
                c, s = np.array([x + w / 2, y + h / 2]), max(w, h) / PIXEL_STD
            else:
                raise ConfigError(f"episode {ep.id!r}: person {p} needs meta center/scale or a box")
            lab = (j[p, :, 2] > 0) & np.isfinite(j[p, :, :2]).all(-1)
            joints = np.where(lab[:, None], j[p, :, :2] + 1.0, -1.0)         # 0-based -> MATLAB 1-based
            records.append({"image": image, "center": (c + 1.0).tolist() if np.isfinite(c).all() else [-1.0, -1.0],
                            "scale": s, "joints": joints.tolist(), "joints_vis": lab.astype(int).tolist()})
    out = root / ann_file
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(records, indent=1))
