"""Elderly gestures (paper 002, sections 2 and 4: the MOBOT "Task-6a" gestural commands of elderly patients seated
2.5 m in front of a robotic rollator, recorded with Kinect RGB-D and an HD camera).

The real data was distributed on request by the MOBOT consortium and its file format was never published
(reference datasets.md section 5: "not obtainable / unknown"). This adapter therefore reads **the project's own
format**, which the simulator writes and into which a copy of the real recordings can be converted::

    <root>/meta.json               {"fps": 30.0, "skeleton": "coco17", "gestures": [...]}  (fps required)
    <root>/labels.csv              header "subject,video,gesture,start_frame,end_frame", one row per instance
    <root>/videos/<video>.mp4      optional RGB recording, <video> = "<subject>_<take>"
    <root>/mocap/<video>.npz       optional arrays aligned frame for frame with the video, at meta.json's fps:
                                     joints     (T, J, 3) float, metres (NaN where a marker was lost)
                                     angles     (T, 4)    float, degrees: left hip, right hip, left knee, right knee
                                     confidence (T, J)    float in [0, 1]

Frames are **0-based and inclusive**: a row ``p01,p01_t01,Help,30,89`` is the 60 frames 30..89 of
``p01_t01``. Every video named in labels.csv needs a video file, a mocap file or both; ``end_frame`` must lie
inside the recording (mocap ``T``; the video's frame count where there is no mocap). ``skeleton`` names a layout
of bench.geometry.skeletons (default coco17); ``gestures`` lists the allowed class names (default: the 8 of paper 002's
experiments). One Episode per labelled instance, arrays sliced to its frames, a lazy ``frames`` reader of the
video segment (OpenCV) when the video exists.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Callable, Iterator, Mapping, Sequence

import numpy as np

from bench.core import safe_io
from bench.datasets.base import Dataset, SplitProtocol, leave_one_subject_out
from bench.core.errors import DatasetError
from bench.geometry.skeletons import LAYOUTS
from bench.core.types import Episode

__all__ = ["Gestures", "GESTURES", "NO_COMMAND", "ANGLES", "COLUMNS", "write"]

# Paper 002, footnote 1: the 8 gestures of the 8-subject subset of Task-6a used in its experiments.
GESTURES = ("Help", "WantStandUp", "PerformTask", "WantSitDown", "ComeCloser", "ComeHere", "LetsGo", "Park")
# The label of a command-free stretch of a continuous recording (gesture spotting: bench.report.spotting); a set
# that has them lists it among its meta.json "gestures".
NO_COMMAND = "NoCommand"
ANGLES = ("left_hip", "right_hip", "left_knee", "right_knee")    # paper 002's column order (Table 1, Fig. 6)
COLUMNS = ("subject", "video", "gesture", "start_frame", "end_frame")
_META_KEYS = {"fps", "skeleton", "gestures", "notes"}
_MOCAP_KEYS = {"joints", "angles", "confidence"}


def _read_meta(path: Path) -> dict[str, object]:
    if not path.is_file():
        raise DatasetError('missing meta.json: expected {"fps": <frames per second>, ...}', path=path)
    meta = safe_io.read_json(path)
    if not isinstance(meta, dict):
        raise DatasetError(f"expected a JSON object, found {type(meta).__name__}", path=path)
    unknown = sorted(set(meta) - _META_KEYS)
    if unknown:
        raise DatasetError(f"unknown keys {unknown}; expected some of {sorted(_META_KEYS)}", path=path)
    fps = meta.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps < float("inf"):
        raise DatasetError(f"expected 'fps' to be a positive number, found {fps!r}", path=path)
    skel = meta.get("skeleton", "coco17")
    if skel not in LAYOUTS:
        raise DatasetError(f"unknown skeleton {skel!r}; expected one of {', '.join(LAYOUTS)}", path=path)
    gestures = meta.get("gestures", list(GESTURES))
    if not (isinstance(gestures, list) and gestures and all(isinstance(g, str) and g for g in gestures)):
        raise DatasetError(f"expected 'gestures' to be a non-empty list of names, found {gestures!r}", path=path)
    return {"fps": float(fps), "skeleton": skel, "gestures": tuple(gestures)}


def _read_labels(path: Path, gestures: Sequence[str]) -> list[tuple[int, dict[str, str], int, int]]:
    """labels.csv → ``[(line, row, start, end)]``; every check names the line."""
    if not path.is_file():
        raise DatasetError(f"missing labels.csv: expected a CSV with header {','.join(COLUMNS)}", path=path)
    text = safe_io.read_text(path)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise DatasetError(f"expected CSV rows: {exc}", path=path) from None
    if not rows:
        raise DatasetError(f"expected a header line {','.join(COLUMNS)}, found an empty file", path=path, line=1)
    header = [h.strip() for h in rows[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise DatasetError(f"missing columns {missing}; expected a header with {','.join(COLUMNS)}, found "
                           f"{','.join(header)}", path=path, line=1)
    out = []
    for lineno, raw in enumerate(rows[1:], start=2):
        if not raw or all(not f.strip() for f in raw):
            continue
        if len(raw) != len(header):
            raise DatasetError(f"expected {len(header)} fields, found {len(raw)}", path=path, line=lineno)
        row = {h: f.strip() for h, f in zip(header, raw)}
        frames = []
        for col in ("start_frame", "end_frame"):
            try:
                value = int(row[col])
            except ValueError:
                raise DatasetError(f"expected an integer {col} (0-based frame index), found {row[col]!r}",
                                   path=path, line=lineno) from None
            if value < 0:
                raise DatasetError(f"expected {col} >= 0 (frames are 0-based), found {value}", path=path, line=lineno)
            frames.append(value)
        start, end = frames
        if start > end:
            raise DatasetError(f"expected start_frame <= end_frame (inclusive), found {start} > {end}",
                               path=path, line=lineno)
        if row["gesture"] not in gestures:
            raise DatasetError(f"unknown gesture {row['gesture']!r}; expected one of {', '.join(gestures)}",
                               path=path, line=lineno)
        if not row["subject"] or not row["video"].startswith(row["subject"] + "_"):
            raise DatasetError(f"expected video named '<subject>_<take>' for subject {row['subject']!r}, found "
                               f"{row['video']!r}", path=path, line=lineno)
        out.append((lineno, row, start, end))
    return out


def _read_mocap(path: Path, num_joints: int) -> dict[str, np.ndarray]:
    arrays = safe_io.load_npz(path)
    unknown = sorted(set(arrays) - _MOCAP_KEYS)
    if unknown or not arrays:
        raise DatasetError(f"expected arrays among {sorted(_MOCAP_KEYS)}, found {sorted(arrays)}", path=path)
    expected = {"joints": (num_joints, 3), "angles": (len(ANGLES),), "confidence": (num_joints,)}
    lengths = set()
    for key, arr in arrays.items():
        if arr.ndim != 1 + len(expected[key]) or arr.shape[1:] != expected[key] or arr.dtype.kind not in "fiu":
            want = "(T, " + ", ".join(str(d) for d in expected[key]) + ")"
            raise DatasetError(f"expected {key} of shape {want} numbers, found {arr.shape} {arr.dtype}", path=path)
        arr = arr.astype(np.float64)
        if np.isinf(arr).any():
            raise DatasetError(f"{key} holds infinite values", path=path)
        if key == "confidence" and (np.isnan(arr).any() or (arr < 0).any() or (arr > 1).any()):
            raise DatasetError("expected confidence in [0, 1] everywhere", path=path)
        arrays[key] = arr
        lengths.add(arr.shape[0])
    if len(lengths) != 1:
        raise DatasetError(f"expected every array to have the same number of frames, found "
                           f"{ {k: v.shape[0] for k, v in arrays.items()} }", path=path)
    return arrays


def _cv2():
    try:
        import cv2
    except ImportError:
        raise ImportError("reading gesture videos needs OpenCV: pip install 'hri-bench[vision]'") from None
    return cv2


def _video_frame_count(path: Path) -> int:
    cv2 = _cv2()
    safe_io.open_regular(path).close()               # a pipe or device would block the decoder
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise DatasetError("expected a video OpenCV can open", path=path)
        return int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        cap.release()


def _segment_reader(path: Path, start: int, end: int) -> Callable[[], Iterator[np.ndarray]]:
    """A lazy reader of frames ``start..end`` (inclusive) of ``path``, as BGR ``(H, W, 3)`` uint8 arrays."""

    def frames() -> Iterator[np.ndarray]:
        cv2 = _cv2()
        cap = cv2.VideoCapture(str(path))
        if not cap.isOpened():
            raise DatasetError("expected a video OpenCV can open", path=path)
        try:
            cap.set(cv2.CAP_PROP_POS_FRAMES, start)
            for k in range(start, end + 1):
                ok, img = cap.read()
                if not ok:
                    raise DatasetError(f"video ended before frame {k} (segment {start}..{end})", path=path)
                yield img
        finally:
            cap.release()

    return frames


class Gestures(Dataset):
    """Elderly gestural commands (paper 002), in the project's own documented format (no public release)."""

    name = "gestures"
    tasks = ("action", "joint-angles")
    description = "elderly gesture commands of paper 002 (8 classes; project format: videos + labels.csv + mocap)"

    def _load(self) -> list[Episode]:
        meta = _read_meta(self._read(self.root / "meta.json"))
        skeleton = LAYOUTS[str(meta["skeleton"])]
        labels_path = self.root / "labels.csv"
        rows = _read_labels(self._read(labels_path) if labels_path.is_file() else labels_path,
                            meta["gestures"])  # type: ignore[arg-type]
        recordings: dict[str, tuple[dict[str, np.ndarray], Path | None, int]] = {}
        episodes, seen = [], {}
        for lineno, row, start, end in rows:
            video = row["video"]
            if video not in recordings:
                mp4, npz = self.root / "videos" / f"{video}.mp4", self.root / "mocap" / f"{video}.npz"
                if not mp4.exists() and not npz.exists():
                    raise DatasetError(f"unknown video {video!r}: neither videos/{video}.mp4 nor mocap/{video}.npz "
                                       f"exists", path=labels_path, line=lineno)
                arrays = _read_mocap(self._read(npz), skeleton.num_joints) if npz.exists() else {}
                length = next(iter(arrays.values())).shape[0] if arrays else _video_frame_count(mp4)
                recordings[video] = (arrays, mp4 if mp4.is_file() else None, length)
            arrays, mp4, length = recordings[video]
            if end >= length:
                raise DatasetError(f"end_frame {end} is past the end of {video!r}, which has {length} frames "
                                   f"(0..{length - 1})", path=labels_path, line=lineno)
            eid = f"{video}_{start:06d}_{end:06d}"
            if eid in seen:
                raise DatasetError(f"instance {video} {start}..{end} is listed twice (first on line {seen[eid]})",
                                   path=labels_path, line=lineno)
            seen[eid] = lineno
            seg = slice(start, end + 1)
            extra = {k: v for k, v in row.items() if k not in COLUMNS}
            episodes.append(Episode(
                id=eid, dataset=self.name, subject=row["subject"], fps=float(meta["fps"]),  # type: ignore[arg-type]
                skeleton=skeleton, labels={"action": row["gesture"], "category": "gesture"},
                joints3d=arrays["joints"][seg] if "joints" in arrays else None,          # (T, J, 3) m
                confidence=arrays["confidence"][seg] if "confidence" in arrays else None,  # (T, J)
                angles=arrays["angles"][seg] if "angles" in arrays else None,            # (T, 4) deg
                frames=_segment_reader(mp4, start, end) if mp4 is not None else None,
                meta={"video": video, "start_frame": start, "end_frame": end, "recording_frames": length,
                      "labels_line": lineno, "angle_names": ANGLES, **({"extra": extra} if extra else {})},
            ))
        return episodes

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        loso = leave_one_subject_out()
        return {"loso": SplitProtocol("loso", "leave-one-subject-out (paper 002 reports accuracy per patient)",
                                      loso.folds)}


def write(episodes: Sequence[Episode], root: Path, **options: object) -> None:
    """Write gesture episodes as meta.json, labels.csv and mocap/<video>.npz under ``root``.

    An episode with ``meta["video"]`` and ``meta["start_frame"]`` is placed at those frames of that recording
    (several instances share one recording; frames no instance covers are NaN, confidence 0); one without them
    becomes its own recording ``<subject>_<id>`` from frame 0. Videos are not written (the renderer puts them in
    ``videos/``). Options: ``gestures`` (class list for meta.json, default the 8 of paper 002).
    """
    gestures = list(options.pop("gestures", GESTURES))  # type: ignore[arg-type]
    if options:
        raise DatasetError(f"gestures.write accepts only 'gestures', got {sorted(options)}")
    if not episodes:
        raise DatasetError("gestures.write needs at least one episode")
    root = Path(root)
    fps = {e.fps for e in episodes}
    skel = {e.skeleton.name for e in episodes}
    if len(fps) != 1 or len(skel) != 1:
        raise DatasetError(f"expected one fps and one skeleton for all episodes, found fps {sorted(fps)}, "
                           f"skeletons {sorted(skel)}")
    placed: dict[str, list[tuple[Episode, int]]] = {}
    rows = []
    for ep in episodes:
        video = str(ep.meta.get("video", f"{ep.subject}_{ep.id}"))
        start = int(ep.meta.get("start_frame", 0))  # type: ignore[arg-type]
        n = ep.num_frames
        if n == 0:
            raise DatasetError(f"episode {ep.id!r} has no per-frame arrays to write")
        if ep.labels.get("action") not in gestures:
            raise DatasetError(f"episode {ep.id!r}: gesture {ep.labels.get('action')!r} is not one of {gestures}")
        placed.setdefault(video, []).append((ep, start))
        rows.append((ep.subject, video, ep.labels.get("action", ""), start, start + n - 1))
    (root / "mocap").mkdir(parents=True, exist_ok=True)
    for video, items in placed.items():
        length = max(int(ep.meta.get("recording_frames", 0)) for ep, _ in items)  # type: ignore[arg-type]
        length = max(length, max(s + ep.num_frames for ep, s in items))
        out: dict[str, np.ndarray] = {}
        for key, fill in (("joints3d", np.nan), ("angles", np.nan), ("confidence", 0.0)):
            present = [(getattr(ep, key), s) for ep, s in items if getattr(ep, key) is not None]
            if not present:
                continue
            arr = np.full((length, *present[0][0].shape[1:]), fill)
            for values, s in present:
                arr[s:s + values.shape[0]] = values
            out[{"joints3d": "joints"}.get(key, key)] = arr
        np.savez(root / "mocap" / f"{video}.npz", **out)
    with (root / "labels.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        w.writerows(rows)
    (root / "meta.json").write_text(json.dumps({"fps": fps.pop(), "skeleton": skel.pop(), "gestures": gestures},
                                               indent=2) + "\n")
