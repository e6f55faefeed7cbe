"""AIST++ (Li et al., ICCV 2021): 3D keypoints of dancers, in the layout of google/aistplusplus_api.

On disk (``<root>``)::

    keypoints3d/<seq>.pkl   {'keypoints3d': (N, 17, 3) float64, 'keypoints3d_optim': (N, 17, 3) float64}
    cameras/setting<k>.json, cameras/mapping.txt   "<seq> <setting>" per line
    splits/crossmodal_{train,val,test}.txt          one sequence name per line
    splits/ignore_list.txt (or ignore_list.txt)     sequences to exclude

Units at load: centimetres → metres; the world frame keeps AIST++'s axes (Y up, origin not on the floor).
COCO-17 joint order. Exactly 60 fps (the API hard-codes it; do not trust video containers).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from bench.datasets.base import Dataset, SplitProtocol, read_text, safe_pickle_load, single_split
from bench.core.errors import DatasetError
from bench.geometry.skeletons import COCO17
from bench.core.types import Episode

__all__ = ["AISTPP", "parse_sequence_name", "GENRES", "write"]

FPS = 60.0
GENRES = {"gBR": "Break", "gHO": "House", "gJB": "Ballet Jazz", "gJS": "Street Jazz", "gKR": "Krump",
          "gLH": "LA-style Hip-hop", "gLO": "Lock", "gMH": "Middle Hip-hop", "gPO": "Pop", "gWA": "Waack"}
_NAME = re.compile(r"^(g[A-Z]{2})_(s[A-Z]{2})_(c\w+?)_(d\d{2})_(m[A-Z]{2}\d)_(ch\d{2})$")


def parse_sequence_name(name: str) -> dict[str, str]:
    """``gBR_sBM_cAll_d04_mBR0_ch03`` → genre, situation, camera, dancer, music, choreography."""
    m = _NAME.match(name)
    if not m:
        raise DatasetError(f"expected a sequence name like gBR_sBM_cAll_d04_mBR0_ch03, got {name!r}")
    genre, situation, camera, dancer, music, choreo = m.groups()
    if genre not in GENRES:
        raise DatasetError(f"unknown AIST++ genre {genre!r} in {name!r}; expected one of {', '.join(GENRES)}")
    return {"genre": genre, "situation": situation, "camera": camera, "dancer": dancer, "music": music,
            "choreo": choreo}


def _read_list(path: Path) -> list[str]:
    names = []
    for lineno, raw in enumerate(read_text(path).splitlines(), start=1):
        line = raw.strip()  # the official ignore list has a trailing space on one line
        if not line:
            continue
        if not _NAME.match(line):
            raise DatasetError(f"expected one sequence name per line, got {raw!r}", path=path, line=lineno)
        names.append(line)
    return names


class AISTPP(Dataset):
    """AIST++ dance motion: 3D COCO-17 keypoints at 60 fps (real; CC BY 4.0 annotations)."""

    name = "aistpp"
    tasks = ("fusion", "joint-angles")
    description = "AIST++ dance 3D keypoints (COCO-17, 60 fps, cm -> m, Y up)"

    def __init__(self, root=None, *, use_optim: bool = True):
        super().__init__(root)
        # keypoints3d_optim is the smoothed, NaN-free version that AIST++ fits its SMPL models to.
        self.use_optim = use_optim

    def _lists(self) -> dict[str, list[str]]:
        out: dict[str, list[str]] = {}
        for split in ("train", "val", "test"):
            p = self.root / "splits" / f"crossmodal_{split}.txt"
            if p.is_file():
                out[split] = _read_list(self._read(p))
        for p in (self.root / "splits" / "ignore_list.txt", self.root / "ignore_list.txt"):
            if p.is_file():
                out["ignore"] = _read_list(self._read(p))
                break
        return out

    def _settings(self) -> dict[str, str]:
        p = self.root / "cameras" / "mapping.txt"
        if not p.is_file():
            return {}
        mapping = {}
        for lineno, raw in enumerate(read_text(self._read(p)).splitlines(), start=1):
            parts = raw.split()
            if not parts:
                continue
            if len(parts) != 2:
                raise DatasetError(f"expected '<sequence> <setting>', got {raw!r}", path=p, line=lineno)
            mapping[parts[0]] = parts[1]
        return mapping

    def _load(self) -> list[Episode]:
        kp_dir = self.root / "keypoints3d"
        if not kp_dir.is_dir():
            raise DatasetError("expected a keypoints3d/ folder of <sequence>.pkl files", path=kp_dir)
        files = sorted(kp_dir.glob("*.pkl"))
        if not files:
            raise DatasetError("expected at least one <sequence>.pkl in keypoints3d/, found none", path=kp_dir)
        self._split_lists = self._lists()
        ignore = set(self._split_lists.get("ignore", []))
        settings = self._settings()
        episodes = []
        for path in files:
            seq = path.stem
            if seq in ignore:
                continue
            fields = parse_sequence_name(seq)
            data = safe_pickle_load(self._read(path))
            key = "keypoints3d_optim" if self.use_optim else "keypoints3d"
            if not isinstance(data, dict) or key not in data:
                found = sorted(data) if isinstance(data, dict) else type(data).__name__
                raise DatasetError(f"expected a dict with key {key!r}, found {found}", path=path)
            kp = np.asarray(data[key], dtype=np.float64)
            if kp.ndim != 3 or kp.shape[1:] != (17, 3):
                raise DatasetError(f"expected {key} of shape (N, 17, 3), found {kp.shape}", path=path)
            if not np.isfinite(kp).all() and self.use_optim:
                raise DatasetError(f"{key} has {int((~np.isfinite(kp)).sum())} non-finite values", path=path)
            episodes.append(Episode(
                id=seq, dataset=self.name, subject=fields["dancer"], fps=FPS, skeleton=COCO17,
                labels={"genre": fields["genre"], "category": "dance", "situation": fields["situation"]},
                joints3d=kp / 100.0,  # (N, 17, 3) cm -> m
                meta={"camera_setting": settings.get(seq, ""), "source_key": key, "axes": "Y up"},
            ))
        return episodes

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        protocols = dict(super().split_protocols())
        protocols["all"] = single_split("all", "every sequence not on the ignore list is a test sequence",
                                        lambda eps: ([], list(eps)))

        def crossmodal(eps):
            self.episodes()
            lists = self._split_lists
            train, test = set(lists.get("train", [])), set(lists.get("test", []))
            return [e for e in eps if e.id in train], [e for e in eps if e.id in test]

        protocols["crossmodal"] = single_split(
            "crossmodal", "AIST++ crossmodal_train / crossmodal_test lists, minus ignore_list", crossmodal)
        return protocols


def write(episodes: Sequence[Episode], root: Path, *, splits: Mapping[str, Sequence[str]] | None = None) -> None:
    """Write episodes (COCO-17 ``joints3d`` in metres, Y up, 60 fps) in the AIST++ annotation layout.

    ``keypoints3d/<id>.pkl`` holds both arrays in centimetres (the same data as ``keypoints3d`` and
    ``keypoints3d_optim``); ``splits`` maps ``train``/``val``/``test``/``ignore`` to sequence names.
    Episode ids must be AIST++ sequence names.
    """
    import pickle

    root = Path(root)
    (root / "keypoints3d").mkdir(parents=True, exist_ok=True)
    for ep in episodes:
        parse_sequence_name(ep.id)
        if ep.joints3d is None or ep.joints3d.shape[1:] != (17, 3):
            raise DatasetError(f"episode {ep.id!r}: expected joints3d of shape (N, 17, 3)")
        if abs(ep.fps - FPS) > 1e-9:
            raise DatasetError(f"episode {ep.id!r}: AIST++ is exactly {FPS:g} fps, got {ep.fps}")
        cm = np.asarray(ep.joints3d, dtype=np.float64) * 100.0
        with open(root / "keypoints3d" / f"{ep.id}.pkl", "wb") as fh:
            pickle.dump({"keypoints3d": cm, "keypoints3d_optim": cm.copy()}, fh, protocol=4)
    (root / "splits").mkdir(exist_ok=True)
    for name, seqs in (splits or {}).items():
        fname = "ignore_list.txt" if name == "ignore" else f"crossmodal_{name}.txt"
        (root / "splits" / fname).write_text("\n".join(seqs) + ("\n" if seqs else ""))
