"""The D-LSAM release (kazuhiro1999/data-assimilation): VR upper body, smartphone full body, multi-camera truth.

On disk (``<root>``), as the authors' ``dataset.py`` ``MotionDataLoader`` reads it::

    motion_daily(1).pkl  motion_dance(1).pkl  motion_sport(1).pkl     (1) = training files
    motion_daily(2).pkl  motion_dance(2).pkl  motion_sport(2).pkl     (2) = test files

Each file is a pickled dict::

    {sequence_key: {'MultipleCameras': {'positions': (T, 18, 3), 'invalid_indices': [frame, ...]},   # truth
                    'IOBT':            {'positions': (T_i, 10 or 18, 3), 'invalid_indices': [...]},  # Quest 3
                    'TDPT':            {'positions': (T_t, 18, 3), 'invalid_indices': [...]}}}       # phone

``invalid_indices`` is optional (the authors' loader defaults it to ``[]``). Frames are at exactly 60 Hz; the
three streams of a sequence may differ in length (the authors' loader uses the shortest). Joints are the 18
Unity Humanoid bones of ``bench.geometry.skeletons.UNITY18``, root Hips (index 0), Y up, metres. IOBT (Meta Quest 3
inside-out body tracking) supplies the first 10 bones, Hips .. RightHand: the authors' code indexes those 10
out of the array (``positions_iobt[:, upper_body_indices]``), so an IOBT array of 10 or of 18 joints is
accepted, and only the first 10 are kept. Any other joint count (e.g. a raw 54-bone Unity export) is refused.

Per sequence one :class:`Episode`: ``joints3d`` = MultipleCameras (the ground truth), labels ``category``
(daily, dance, sport) and ``file_index`` ("1" train, "2" test), and two streams measured at ``k / 60`` s:
``upper`` (IOBT, joints 0..9) and ``full`` (TDPT, all 18), both with ``delay=0``: the fusion task applies the
protocol's delay (the paper's 0.4 s) itself. ``meta["invalid_indices"]`` holds each stream's invalid frames as
the file lists them; the arrays themselves must be finite (a NaN is refused, naming the stream and frame).
Pickles are read with the restricted unpickler (numpy arrays and plain containers only).

The release itself is only on the authors' Google Drive and carries no licence; nothing of it ships here.
:func:`write` writes episodes back in this layout, so the simulator can produce D-LSAM-shaped data.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from bench.datasets.base import Dataset, SplitProtocol, safe_pickle_load, single_split
from bench.core.errors import DatasetError
from bench.geometry.skeletons import UNITY18
from bench.core.types import Episode, Stream

__all__ = ["DLSAM", "write", "FPS", "CATEGORIES", "SOURCES", "UPPER_JOINTS"]

FPS = 60.0
CATEGORIES = ("daily", "dance", "sport")
SOURCES = ("MultipleCameras", "IOBT", "TDPT")       # the three keys of every sequence, as in the release
UPPER_JOINTS: tuple[int, ...] = tuple(range(10))    # Hips .. RightHand, the bones IOBT tracks
_FILE = re.compile(r"^motion_(daily|dance|sport)\(([12])\)\.pkl$")
_IOBT_COUNTS = (len(UPPER_JOINTS), UNITY18.num_joints)


def _file_name(category: str, file_index: str) -> str:
    return f"motion_{category}({file_index}).pkl"


def _positions(entry: object, where: str, joints: tuple[int, ...], path: Path) -> np.ndarray:
    """``entry['positions']`` as float64 ``(T, J, 3)`` metres, J one of ``joints``, finite."""
    if not isinstance(entry, dict) or "positions" not in entry:
        found = sorted(map(str, entry)) if isinstance(entry, dict) else type(entry).__name__
        raise DatasetError(f"{where}: expected a dict with key 'positions', found {found}", path=path)
    try:
        pos = np.asarray(entry["positions"], dtype=np.float64)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}['positions']: expected a numeric array (T, J, 3), found "
                           f"{type(entry['positions']).__name__}", path=path) from None
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[1] not in joints or pos.shape[0] == 0:
        want = " or ".join(str(j) for j in joints)
        raise DatasetError(f"{where}['positions']: expected shape (T>0, {want}, 3), found {pos.shape}", path=path)
    bad = ~np.isfinite(pos)
    if bad.any():
        frame = int(np.argwhere(bad)[0][0])
        raise DatasetError(f"{where}['positions']: {int(bad.sum())} non-finite values, first at frame {frame}; "
                           "expected finite positions (invalid frames belong in 'invalid_indices')", path=path)
    return pos


def _invalid(entry: dict, where: str, n_frames: int, path: Path) -> tuple[int, ...]:
    """``entry['invalid_indices']`` (optional) as sorted frame indices in ``0 .. n_frames-1``."""
    raw = entry.get("invalid_indices", [])
    values = raw.tolist() if isinstance(raw, np.ndarray) else raw
    if not isinstance(values, (list, tuple)) or not all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in values):
        raise DatasetError(f"{where}['invalid_indices']: expected a list of frame integers, found {raw!r:.80}",
                           path=path)
    out = sorted({int(v) for v in values})
    if out and not (0 <= out[0] and out[-1] < n_frames):
        raise DatasetError(f"{where}['invalid_indices']: expected frames in 0..{n_frames - 1}, found "
                           f"{out[0] if out[0] < 0 else out[-1]}", path=path)
    return tuple(out)


class DLSAM(Dataset):
    """The D-LSAM motion release: IOBT upper body, TDPT full body and multi-camera truth, 60 Hz, Unity-18."""

    name = "dlsam"
    tasks = ("fusion", "joint-angles")
    description = "D-LSAM release: Quest 3 upper body + smartphone full body + multi-camera truth (Unity-18, 60 Hz)"

    def _load(self) -> list[Episode]:
        # every entry named like a release file is read (a pipe, folder or loop under that name is an error,
        # not silently skipped)
        files = sorted(p for p in self.root.iterdir() if _FILE.match(p.name))
        if not files:
            raise DatasetError("expected motion_{daily,dance,sport}({1,2}).pkl files, found none", path=self.root)
        episodes: list[Episode] = []
        seen: dict[str, Path] = {}
        for path in files:
            category, file_index = _FILE.match(path.name).groups()  # type: ignore[union-attr]
            data = safe_pickle_load(self._read(path))
            if not isinstance(data, dict):
                raise DatasetError(f"expected a dict {{sequence_key: {{{', '.join(SOURCES)}}}}}, found "
                                   f"{type(data).__name__}", path=path)
            for key in sorted(data, key=str):
                if str(key) in seen:
                    # The authors' loader merges files with dict.update, silently keeping the later one.
                    raise DatasetError(f"sequence {key!r} appears again (first in {seen[str(key)].name}); "
                                       "expected unique sequence keys across files", path=path)
                seen[str(key)] = path
                episodes.append(self._episode(str(key), data[key], category, file_index, path))
        return episodes

    def _episode(self, key: str, seq: object, category: str, file_index: str, path: Path) -> Episode:
        if not isinstance(seq, dict) or not all(s in seq for s in SOURCES):
            found = sorted(map(str, seq)) if isinstance(seq, dict) else type(seq).__name__
            raise DatasetError(f"sequence {key!r}: expected keys {list(SOURCES)}, found {found}", path=path)
        full = (UNITY18.num_joints,)
        truth = _positions(seq["MultipleCameras"], f"{key}['MultipleCameras']", full, path)  # (T, 18, 3)
        iobt = _positions(seq["IOBT"], f"{key}['IOBT']", _IOBT_COUNTS, path)                 # (T_i, 10|18, 3)
        tdpt = _positions(seq["TDPT"], f"{key}['TDPT']", full, path)                          # (T_t, 18, 3)
        invalid = {src: _invalid(seq[src], f"{key}[{src!r}]", arr.shape[0], path)
                   for src, arr in zip(SOURCES, (truth, iobt, tdpt))}
        upper = Stream("upper", iobt[:, list(UPPER_JOINTS)].copy(), np.arange(iobt.shape[0]) / FPS,
                       joint_index=UPPER_JOINTS, delay=0.0)
        phone = Stream("full", tdpt, np.arange(tdpt.shape[0]) / FPS,
                       joint_index=tuple(range(UNITY18.num_joints)), delay=0.0)
        return Episode(
            id=key, dataset=self.name, subject="", fps=FPS, skeleton=UNITY18,
            labels={"category": category, "file_index": file_index},
            joints3d=truth, streams=(upper, phone),
            meta={"file": path.name, "sequence_key": key, "invalid_indices": invalid,
                  "iobt_joints_in_file": int(iobt.shape[1]), "axes": "Y up", "units": "m",
                  "stream_sources": {"upper": "IOBT", "full": "TDPT"}},
        )

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        protocols = dict(super().split_protocols())
        protocols["dlsam-1-2"] = single_split(
            "dlsam-1-2", "the release's own split: motion_*(1).pkl train, motion_*(2).pkl test",
            lambda eps: ([e for e in eps if e.labels.get("file_index") == "1"],
                         [e for e in eps if e.labels.get("file_index") == "2"]))
        return protocols


# -- writer -------------------------------------------------------------------------------------------------------

def _fill_dropped(arr: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    """NaN frames of ``arr (T, J, 3)`` → linearly interpolated values, plus their indices.

    The release marks bad frames with ``invalid_indices`` rather than NaN, so a dropped (NaN) frame is written
    as an interpolated pose listed as invalid.
    """
    bad = ~np.isfinite(arr).all(axis=(1, 2))                                   # (T,)
    if not bad.any():
        return arr, ()
    if bad.all():
        raise ValueError("every frame is NaN")
    t = np.arange(arr.shape[0])
    flat = arr.reshape(arr.shape[0], -1).copy()                                # (T, J*3)
    for c in range(flat.shape[1]):
        flat[bad, c] = np.interp(t[bad], t[~bad], flat[~bad, c])
    return flat.reshape(arr.shape), tuple(int(i) for i in t[bad])


def _entry(arr: np.ndarray, listed: object, what: str, path: Path) -> dict:
    try:
        filled, dropped = _fill_dropped(np.asarray(arr, dtype=np.float64))
    except ValueError:
        raise DatasetError(f"{what}: every frame is NaN; nothing to write", path=path) from None
    invalid = sorted({*(int(i) for i in (listed or ())), *dropped})
    return {"positions": filled, "invalid_indices": invalid}


def _check_timestamps(stream: Stream, what: str, path: Path) -> None:
    expected = np.arange(stream.joints.shape[0]) / FPS
    ts = np.asarray(stream.timestamps, dtype=np.float64)
    if ts.shape != expected.shape or not np.allclose(ts, expected, atol=1e-6):
        raise DatasetError(f"{what}: the release stores frames at k / 60 s from 0; expected timestamps "
                           f"0, 1/60, ..., found {ts[:3].tolist()} ... ({ts.shape[0]} values)", path=path)


def write(episodes: Sequence[Episode], root: Path, **options: object) -> None:
    """Write ``episodes`` as ``root/motion_<category>(<file_index>).pkl`` in the release's layout.

    Each episode needs the Unity-18 skeleton at 60 fps, ``joints3d (T, 18, 3)`` metres, labels ``category``
    (daily/dance/sport) and ``file_index`` ("1"/"2", default "1"), and streams ``upper`` (joints 0..9) and
    ``full`` (all 18) sampled at ``k / 60`` s. The sequence key is ``meta["sequence_key"]`` or the episode id.
    NaN frames are written interpolated and listed in ``invalid_indices`` (with those in
    ``meta["invalid_indices"]``). The pickles hold plain dicts, lists and numpy float64 arrays only, so the
    authors' ``MotionDataLoader`` and the restricted unpickler both read them. IOBT is written with its 10
    upper joints; the authors' ``positions_iobt[:, upper_body_indices]`` reads that as it reads 18.
    """
    if options:
        raise DatasetError(f"dlsam.write takes no options, got {sorted(options)}", path=root)
    root = Path(root)
    files: dict[str, dict[str, dict]] = {}
    for ep in episodes:
        category = str(ep.labels.get("category", ""))
        file_index = str(ep.labels.get("file_index", "1"))
        if category not in CATEGORIES or file_index not in ("1", "2"):
            raise DatasetError(f"episode {ep.id!r}: expected labels category in {list(CATEGORIES)} and file_index "
                               f"'1' or '2', found {category!r}, {file_index!r}", path=root)
        path = root / _file_name(category, file_index)
        if ep.skeleton.name != UNITY18.name or abs(ep.fps - FPS) > 1e-9:
            raise DatasetError(f"episode {ep.id!r}: expected the unity18 skeleton at 60 fps, found "
                               f"{ep.skeleton.name} at {ep.fps} fps (resample first)", path=path)
        if ep.joints3d is None or ep.joints3d.shape[1:] != (UNITY18.num_joints, 3):
            shape = None if ep.joints3d is None else ep.joints3d.shape
            raise DatasetError(f"episode {ep.id!r}: expected joints3d (T, 18, 3), found {shape}", path=path)
        names = [s.name for s in ep.streams]
        if "upper" not in names or "full" not in names:
            raise DatasetError(f"episode {ep.id!r}: expected streams 'upper' and 'full', found {names}", path=path)
        upper, phone = ep.stream("upper"), ep.stream("full")
        if tuple(upper.joint_index) != UPPER_JOINTS or upper.joints.shape[1:] != (len(UPPER_JOINTS), 3):
            raise DatasetError(f"episode {ep.id!r}: expected stream 'upper' on joints 0..9 with shape (T, 10, 3), "
                               f"found joints {tuple(upper.joint_index)} shape {upper.joints.shape}", path=path)
        if tuple(phone.joint_index) != tuple(range(18)) or phone.joints.shape[1:] != (18, 3):
            raise DatasetError(f"episode {ep.id!r}: expected stream 'full' on all 18 joints, found joints "
                               f"{tuple(phone.joint_index)} shape {phone.joints.shape}", path=path)
        _check_timestamps(upper, f"episode {ep.id!r} stream 'upper'", path)
        _check_timestamps(phone, f"episode {ep.id!r} stream 'full'", path)
        listed = ep.meta.get("invalid_indices", {})
        listed = listed if isinstance(listed, Mapping) else {}
        key = str(ep.meta.get("sequence_key", ep.id))
        seqs = files.setdefault(path.name, {})
        if key in seqs:
            raise DatasetError(f"two episodes share the sequence key {key!r}", path=path)
        seqs[key] = {
            "MultipleCameras": _entry(ep.joints3d, listed.get("MultipleCameras"), f"{ep.id} joints3d", path),
            "IOBT": _entry(upper.joints, listed.get("IOBT"), f"{ep.id} stream 'upper'", path),
            "TDPT": _entry(phone.joints, listed.get("TDPT"), f"{ep.id} stream 'full'", path),
        }
    root.mkdir(parents=True, exist_ok=True)
    for name, seqs in files.items():
        # Protocol 4 keeps the files readable by the Python 3.8-era TensorFlow code of the release.
        (root / name).write_bytes(pickle.dumps(seqs, protocol=4))
