"""The official MPII validation ground truth, ``mpii_gt_val.mat`` / ``gt_valid.mat`` (the files HRNet and MMPose
evaluate against), and prediction files ``pred.mat`` as they write them.

Ground truth variables (MATLAB 1-based pixels): ``dataset_joints`` (1, 16) joint names, ``jnt_missing`` (16, N) 1
where a joint is not annotated, ``pos_gt_src`` (16, 2, N) joints, ``headboxes_src`` (2, 2, N) head box corners
``[[x1, y1], [x2, y2]]``. Predictions: ``preds`` (N, 16, 2), 1-based pixels, persons in the ground truth's order.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.core import safe_io
from bench.core.errors import DatasetError

__all__ = ["MpiiGroundTruth", "MPII_MAT_JOINTS", "read_mpii_gt", "read_mpii_preds"]

# the names of dataset_joints, in MPII-16 order (bench.geometry.skeletons.MPII16)
MPII_MAT_JOINTS = ("rank", "rkne", "rhip", "lhip", "lkne", "lank", "pelv", "thor", "neck", "head", "rwri", "relb",
                   "rsho", "lsho", "lelb", "lwri")


@dataclass(frozen=True, slots=True)
class MpiiGroundTruth:
    joints: np.ndarray        # (N, 16, 2) MATLAB 1-based pixels
    missing: np.ndarray       # (N, 16) bool: not annotated
    head_boxes: np.ndarray    # (N, 2, 2) corners [[x1, y1], [x2, y2]], 1-based pixels

    @property
    def num_persons(self) -> int:
        return int(self.joints.shape[0])


def _loadmat(path: Path) -> dict:
    try:
        from scipy.io import loadmat
    except ImportError as exc:   # pragma: no cover - scipy is a dependency
        raise DatasetError(f"reading .mat files needs scipy ({exc})", path=path) from None
    raw = safe_io.read_bytes(path, kind="npz")
    try:
        return loadmat(io.BytesIO(raw))
    except Exception as exc:  # noqa: BLE001 - any failure to parse is a bad file
        raise DatasetError(f"expected a MATLAB .mat file, it is unreadable ({type(exc).__name__}: {str(exc)[:120]})",
                           path=path) from None


def _array(d: dict, key: str, path: Path, ndim: int) -> np.ndarray:
    if key not in d:
        found = ", ".join(k for k in d if not k.startswith("__")) or "none"
        raise DatasetError(f"expected a variable {key!r} (found {found})", path=path)
    a = np.asarray(d[key])
    if a.ndim != ndim or a.dtype.kind not in "biuf":
        raise DatasetError(f"{key}: expected a numeric array of {ndim} dimensions, found {a.dtype} {a.shape}",
                           path=path)
    return a.astype(np.float64)


def read_mpii_gt(path: str | os.PathLike[str]) -> MpiiGroundTruth:
    """``mpii_gt_val.mat``: the joints, missing flags and head boxes of every person, checked for shape and order."""
    p = Path(path)
    d = _loadmat(p)
    if "dataset_joints" in d:
        names = tuple(str(np.asarray(n).ravel()[0]) for n in np.asarray(d["dataset_joints"]).ravel())
        if names != MPII_MAT_JOINTS:
            raise DatasetError(f"dataset_joints: expected the MPII-16 order {', '.join(MPII_MAT_JOINTS)}, found "
                               f"{', '.join(names)}", path=p)
    pos = _array(d, "pos_gt_src", p, 3)
    missing = _array(d, "jnt_missing", p, 2)
    boxes = _array(d, "headboxes_src", p, 3)
    n = pos.shape[2]
    if pos.shape != (16, 2, n) or missing.shape != (16, n) or boxes.shape != (2, 2, n):
        raise DatasetError(f"expected pos_gt_src (16, 2, N), jnt_missing (16, N), headboxes_src (2, 2, N); found "
                           f"{pos.shape}, {missing.shape}, {boxes.shape}", path=p)
    if not np.isfinite(boxes).all():
        raise DatasetError("headboxes_src: expected finite head boxes", path=p)
    return MpiiGroundTruth(joints=pos.transpose(2, 0, 1), missing=missing.T > 0, head_boxes=boxes.transpose(2, 0, 1))


def read_mpii_preds(path: str | os.PathLike[str], num_persons: int) -> np.ndarray:
    """``pred.mat``'s ``preds`` as ``(N, 16, 2)`` 1-based pixels (a third column of scores is dropped)."""
    p = Path(path)
    preds = _array(_loadmat(p), "preds", p, 3)
    if preds.shape[0] != num_persons or preds.shape[1] != 16 or preds.shape[2] < 2:
        raise DatasetError(f"preds: expected ({num_persons}, 16, 2) for the {num_persons} persons of the ground "
                           f"truth, found {preds.shape}", path=p)
    return preds[:, :, :2]
