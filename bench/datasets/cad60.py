"""CAD-60, the Cornell Activity Dataset (Sung, Ponce, Selman, Saxena, ICRA 2012): Kinect v1 skeletons of daily
activities, in the format of the author's reader (jysung/activity_detection ``readData.cpp``, ``readSkel.m``).

On disk (``<root>``)::

    data1/ .. data4/                 Person1 .. Person4
        activityLabel.txt            "<10-digit id>,<activity>," per line, then a line "END"
        <id>.txt                     one line per frame: 171 comma-separated numbers and a trailing comma;
                                     the last line is "END"
        <id>/RGB_<n>.png             optional 320x240 images (read lazily through OpenCV)

A skeleton line is ``frame, joint 1 .. 11 x 14 values, joint 12 .. 15 x 4 values``: joints 1-11 carry a 3x3
orientation (row-major), ``ori_conf``, ``x, y, z`` and ``pos_conf``; joints 12-15 (hands, feet) only
``x, y, z, pos_conf``. Positions are OpenNI/NITE real-world millimetres.

The shipped sample (``datasets/samples/cad60``) holds only the four label files, flat in the root, renamed
``activityLabel.txt``, ``activityLabel2.txt`` .. ``activityLabel4.txt`` (Person1..4) and cut without the
trailing ``,`` of the last line and without the ``END`` line. That variant is read leniently (labels only; the
episodes have no joints); the ``dataN/`` layout and every skeleton file are read strictly.

Units at load: millimetres → metres; NITE axes kept (x right, y up, z away from the sensor, in metres).
CAD60 joint order (bench.geometry.skeletons.CAD60). 30 fps (the author's code: "// 30 fps").
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Literal, Mapping, Sequence

import numpy as np

from bench.core import decimal_text, safe_io
from bench.datasets.base import Dataset, SplitProtocol, leave_one_subject_out, random_fraction_split
from bench.core.errors import ConfigError, DatasetError
from bench.geometry.skeletons import CAD60
from bench.core.types import Episode

__all__ = ["CAD60Dataset", "CAD60Skeleton", "LABELS", "ACTIVITIES", "read_activity_labels", "read_skeleton",
           "write", "FPS", "VALUES_PER_LINE"]

FPS = 30.0
VALUES_PER_LINE = 171          # 1 frame number + 11 x 14 + 4 x 4
N_ORIENTED = 11                # joints 1-11 carry an orientation
N_JOINTS = 15
# The 12 activities of Sung et al. (paper 003 counts "12 different activities") ...
ACTIVITIES = ("talking on the phone", "writing on whiteboard", "drinking water", "rinsing mouth with water",
              "brushing teeth", "wearing contact lenses", "talking on couch", "relaxing on couch",
              "cooking (chopping)", "cooking (stirring)", "opening pill container", "working on computer")
# ... plus the two non-activity classes every label file also lists.
LABELS = ("still", *ACTIVITIES, "random")
_ID = re.compile(r"^\d{10}$")
_PERSON_DIR = re.compile(r"^data(\d+)$")
_SAMPLE_LABEL = re.compile(r"^activityLabel(\d*)\.txt$")

# Column indices of one 171-value line.
_ORI_COLS = np.array([1 + 14 * j + k for j in range(N_ORIENTED) for k in range(9)])          # (99,)
_ORI_CONF_COLS = np.array([1 + 14 * j + 9 for j in range(N_ORIENTED)])                        # (11,)
_POS_COLS = np.array([1 + 14 * j + 10 + k for j in range(N_ORIENTED) for k in range(3)]
                     + [155 + 4 * j + k for j in range(4) for k in range(3)])                 # (45,)
_POS_CONF_COLS = np.array([1 + 14 * j + 13 for j in range(N_ORIENTED)] + [155 + 4 * j + 3 for j in range(4)])


@dataclass(frozen=True, slots=True, eq=False)
class CAD60Skeleton:
    """One parsed ``<id>.txt``, in SI units."""

    frame_numbers: np.ndarray           # (T,) int, column 0 of the file
    positions: np.ndarray               # (T, 15, 3) metres, NITE real-world axes, CAD60 order
    position_confidence: np.ndarray     # (T, 15) pos_conf as written (0 or 1 in the release)
    orientations: np.ndarray            # (T, 11, 3, 3) rotation of joints 1-11 (row-major in the file)
    orientation_confidence: np.ndarray  # (T, 11) ori_conf as written


# -- labels -----------------------------------------------------------------------------------------------------

def read_activity_labels(path: Path, *, strict: bool = True,
                         vocabulary: Sequence[str] = LABELS) -> list[tuple[str, str]]:
    """``activityLabel.txt`` → ``[(id, activity), ...]`` in file order; an activity outside ``vocabulary``
    (CAD-60's 14 names by default; other sets in this format pass theirs) is an error naming the line.

    ``strict`` is the official reader's format: ``<10-digit id>,<activity>,`` per line and a final ``END``
    line (lines after it are ignored, as the reader stops there). ``strict=False`` is for the shipped sample's
    quirk only: the ``END`` line may be missing and the last line may lack its trailing comma.
    """
    text = safe_io.read_text(path)
    lines = text.splitlines()
    out: list[tuple[str, str]] = []
    seen: dict[str, int] = {}
    ended = False
    expected = "'<10-digit id>,<activity>,'"
    for lineno, raw in enumerate(lines, start=1):
        line = raw.rstrip("\r")
        if line.strip() == "END":
            ended = True
            break
        if not line.strip():
            raise DatasetError(f"expected {expected}, found an empty line", path=path, line=lineno)
        fields = line.split(",")
        last = lineno == len(lines)
        if len(fields) == 3 and fields[2].strip() == "":
            seq, activity = fields[0], fields[1]
        elif len(fields) == 2 and not strict and last:
            seq, activity = fields            # the sample's cut last line
        else:
            shown = repr(line[:80]) + ("..." if len(line) > 80 else "")
            raise DatasetError(f"expected {expected}, found {shown}", path=path, line=lineno)
        if not _ID.match(seq):
            raise DatasetError(f"expected a sequence id of exactly 10 digits, found {seq!r}", path=path, line=lineno)
        if activity not in vocabulary:
            raise DatasetError(f"unknown activity {activity!r}; expected one of: {', '.join(vocabulary)}",
                               path=path, line=lineno)
        if seq in seen:
            raise DatasetError(f"sequence id {seq} listed twice (first on line {seen[seq]})", path=path, line=lineno)
        seen[seq] = lineno
        out.append((seq, activity))
    if strict and not ended:
        raise DatasetError(f"expected a final line 'END' (the official reader stops at it), found end of file "
                           f"after line {len(lines)}", path=path, line=len(lines) or None)
    return out


# -- skeletons --------------------------------------------------------------------------------------------------

def _parse_lines_slowly(path: Path, lines: Sequence[bytes]) -> np.ndarray:
    """The slow path, line by line: raise naming the first bad line, or return ``(T, 171)`` if there is none.

    Only runs once the fast path has refused the file, so it is also the arbiter of anything the fast
    parser is stricter about than Python's ``float`` (stray spaces around a value, say).
    """
    rows = []
    for i, raw in enumerate(lines):
        line = raw.rstrip(b"\r").decode("utf-8", errors="replace")
        lineno = i + 1
        if not line.endswith(","):
            n = len([f for f in line.split(",") if f.strip()])
            raise DatasetError(f"expected {VALUES_PER_LINE} comma-separated numbers and a trailing comma, found "
                               f"{n} values and no trailing comma (truncated line?)", path=path, line=lineno)
        fields = line[:-1].split(",")
        if len(fields) != VALUES_PER_LINE:
            hint = " (truncated line?)" if len(fields) < VALUES_PER_LINE else ""
            raise DatasetError(f"expected {VALUES_PER_LINE} comma-separated numbers and a trailing comma, found "
                               f"{len(fields)}{hint}", path=path, line=lineno)
        row = []
        for k, f in enumerate(fields):
            try:
                v = float(f)
            except ValueError:
                raise DatasetError(f"expected a number in column {k + 1}, found {f!r}", path=path,
                                   line=lineno) from None
            if not np.isfinite(v):
                raise DatasetError(f"expected a finite number in column {k + 1}, found {f!r}", path=path,
                                   line=lineno)
            row.append(v)
        rows.append(row)
    return np.asarray(rows, dtype=np.float64).reshape(len(rows), VALUES_PER_LINE)


def _field_value(field: bytes) -> float:
    """One field as the slow path reads it: UTF-8 (bad bytes replaced), then ``float``."""
    return float(field.decode("utf-8", errors="replace"))


def _parse_lines_fast(data: bytes, end: int) -> np.ndarray | None:
    """The frame lines ``data[:end]`` (each ending in a newline) -> ``(T, 171)`` float64, or None where the slow
    path must look.

    Whole-file checks: 171 commas a line, the last one right before the newline (CR LF endings taken as LF), so
    every field lies between two commas; each field then as the slow path reads it (:mod:`bench.core.decimal_text`
    reads the decimals at once, ``float`` the rest), finite. Any miss returns None.
    """
    buf = decimal_text.padded_lines(data, end)
    ends = np.flatnonzero(buf == ord(","))                     # (T * 171,) every comma; the padding holds none
    if not len(ends) or len(ends) % VALUES_PER_LINE:
        return None
    t = len(ends) // VALUES_PER_LINE
    line_ends = ends[VALUES_PER_LINE - 1::VALUES_PER_LINE] + 1
    if np.count_nonzero(buf == ord("\n")) != t or not (buf.take(line_ends) == ord("\n")).all():
        return None
    starts = decimal_text.token_starts(ends)
    starts[VALUES_PER_LINE::VALUES_PER_LINE] += 1              # a line's first field starts after the newline
    values = decimal_text.parse_or_none(buf, starts, ends, _field_value)
    return None if values is None else values.reshape(t, VALUES_PER_LINE)


def _parse_skeleton_bytes(path: Path, data: bytes) -> np.ndarray:
    """``<id>.txt`` bytes → ``(T, 171)`` float64, strictly validated; fast on well-formed files."""
    # The last non-empty line must be END; everything before it is frames.
    stripped = decimal_text.stripped_length(data)              # len(data.rstrip())
    end_at = data.rfind(b"\n", 0, stripped) + 1
    if data[end_at:stripped].rstrip(b"\r") != b"END":
        n_lines = data.count(b"\n", 0, stripped) + 1 if stripped else 0
        raise DatasetError("expected a final line 'END', found none (truncated file?)", path=path,
                           line=n_lines or None)
    if not end_at:                                             # data[:end_at]: frames, each ending in b"\n"
        raise DatasetError("expected at least one frame line before 'END', found none", path=path, line=1)
    table = _parse_lines_fast(data, end_at)
    return table if table is not None else _parse_lines_slowly(path, data[:end_at].split(b"\n")[:-1])


def read_skeleton(path: Path) -> CAD60Skeleton:
    """Parse one CAD-60 skeleton file (strict: 171 numbers + trailing comma per line, final ``END``)."""
    data = safe_io.read_bytes(path, kind="text")
    table = _parse_skeleton_bytes(path, data)                   # (T, 171)
    t = table.shape[0]
    return CAD60Skeleton(
        frame_numbers=table[:, 0].astype(np.int64),
        positions=table[:, _POS_COLS].reshape(t, N_JOINTS, 3) / 1000.0,      # mm -> m
        position_confidence=table[:, _POS_CONF_COLS],
        orientations=table[:, _ORI_COLS].reshape(t, N_ORIENTED, 3, 3),
        orientation_confidence=table[:, _ORI_CONF_COLS],
    )


def _image_reader(folder: Path) -> Callable[[], Iterator[np.ndarray]]:
    """A lazy reader of ``<id>/RGB_<n>.png`` in frame order, as BGR ``(240, 320, 3)`` uint8 arrays."""

    def frames() -> Iterator[np.ndarray]:
        try:
            import cv2
        except ImportError:
            raise ImportError("reading CAD-60 images needs OpenCV: pip install 'hri-bench[vision]'") from None
        files = sorted(folder.glob("RGB_*.png"), key=lambda p: int(p.stem.split("_")[1] or 0))
        for p in files:
            img = cv2.imread(str(p), cv2.IMREAD_COLOR)
            if img is None:
                raise DatasetError("expected a readable PNG image", path=p)
            yield img

    return frames


# -- the adapter ------------------------------------------------------------------------------------------------

class CAD60Dataset(Dataset):
    """CAD-60 daily activities: 15-joint Kinect v1 skeletons at 30 fps, 4 persons (real; research use)."""

    name = "cad60"
    tasks = ("action", "joint-angles")
    description = "CAD-60 Kinect skeletons of 12 daily activities + still/random (15 joints, 30 fps, mm -> m)"
    vocabulary: tuple[str, ...] = LABELS        # every name a label file may hold
    activities: tuple[str, ...] = ACTIVITIES    # what classes="activities" keeps

    def _labels(self, activity: str) -> dict[str, str]:
        """An episode's labels from its activity name (subclasses add their own)."""
        return {"action": activity}

    def __init__(self, root=None, *, classes: Literal["all", "activities"] = "all"):
        super().__init__(root)
        if classes not in ("all", "activities"):
            raise ConfigError(f"classes must be 'all' or 'activities', got {classes!r}")
        # "activities" drops still and random: the 12 classes Sung et al. and paper 003 count.
        self.classes = classes

    def _label_files(self) -> tuple[list[tuple[str, Path, Path]], bool]:
        """``[(subject, label file, folder of its skeletons)]`` and whether this is the strict dataN layout."""
        persons = sorted((int(m.group(1)), p) for p in self.root.iterdir()
                         if p.is_dir() and (m := _PERSON_DIR.match(p.name)))
        if persons:
            return [(f"Person{k}", d / "activityLabel.txt", d) for k, d in persons], True
        flat = sorted((int(m.group(1) or 1), p) for p in self.root.iterdir()
                      if p.is_file() and (m := _SAMPLE_LABEL.match(p.name)))
        if flat:
            return [(f"Person{k}", p, self.root) for k, p in flat], False
        raise DatasetError("expected folders data1/ .. data4/ each with activityLabel.txt and <id>.txt skeleton "
                           "files (or the shipped sample's flat activityLabel*.txt), found neither", path=self.root)

    def _load(self) -> list[Episode]:
        entries, strict = self._label_files()
        episodes: list[Episode] = []
        owner: dict[str, Path] = {}
        for subject, label_path, folder in entries:
            if not label_path.is_file():
                raise DatasetError("missing label file: expected activityLabel.txt in every person folder",
                                   path=label_path)
            for seq, activity in read_activity_labels(self._read(label_path), strict=strict,
                                                      vocabulary=self.vocabulary):
                if seq in owner:
                    raise DatasetError(f"sequence id {seq} is also listed in {owner[seq]}", path=label_path)
                owner[seq] = label_path
                if self.classes == "activities" and activity not in self.activities:
                    continue
                skel_path = folder / f"{seq}.txt"
                meta: dict[str, object] = {"sequence_id": seq, "label_file": label_path.name,
                                           "axes": "NITE real-world: x right, y up, z away from the sensor"}
                joints = conf = None
                if skel_path.is_file():
                    sk = read_skeleton(self._read(skel_path))
                    joints, conf = sk.positions, sk.position_confidence
                    meta.update(frame_numbers=sk.frame_numbers, orientations=sk.orientations,
                                orientation_confidence=sk.orientation_confidence)
                elif strict:
                    raise DatasetError(f"sequence {seq} ({activity}) is listed in {label_path.name} but its "
                                       f"skeleton file is missing", path=skel_path)
                else:
                    meta["skeleton"] = "missing (label-only sample)"
                img_dir = folder / seq
                episodes.append(Episode(
                    id=seq, dataset=self.name, subject=subject, fps=FPS, skeleton=CAD60,
                    labels=self._labels(activity), joints3d=joints, confidence=conf,
                    frames=_image_reader(img_dir) if img_dir.is_dir() else None, meta=meta,
                ))
        return episodes

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        loso = leave_one_subject_out()
        return {
            "loso": SplitProtocol("loso", "leave-one-person-out (CAD-60 'new person'): one fold per data1..data4",
                                  loso.folds),
            "random-75-25": random_fraction_split(
                "random-75-25", "seeded 75/25 split of sequences, stratified by activity (paper 003 states a "
                "75/25 split for its own data and no protocol for CAD-60; split per sequence, never per window)",
                test_fraction=0.25, seed=0, stratify="action"),
        }


# -- writer -----------------------------------------------------------------------------------------------------

def _format_lines(ep: Episode) -> str:
    """The 171-value lines of one episode, in the file's units (mm)."""
    j = np.asarray(ep.joints3d, dtype=np.float64)
    t = j.shape[0]
    table = np.zeros((t, VALUES_PER_LINE))
    table[:, 0] = np.asarray(ep.meta.get("frame_numbers", np.arange(1, t + 1)))
    table[:, _POS_COLS] = (j * 1000.0).reshape(t, -1)
    conf = np.ones((t, N_JOINTS)) if ep.confidence is None else np.asarray(ep.confidence, dtype=np.float64)
    table[:, _POS_CONF_COLS] = conf
    ori = ep.meta.get("orientations")
    ori = np.broadcast_to(np.eye(3), (t, N_ORIENTED, 3, 3)) if ori is None else np.asarray(ori)
    table[:, _ORI_COLS] = ori.reshape(t, -1)
    oc = ep.meta.get("orientation_confidence")
    table[:, _ORI_CONF_COLS] = np.ones((t, N_ORIENTED)) if oc is None else np.asarray(oc)
    if not np.isfinite(table).all():
        raise DatasetError(f"episode {ep.id!r}: CAD-60 files cannot hold NaN or inf values")
    # Integers (frame, confidences) as integers where they are; positions to 1 µm, orientations to 1e-6.
    fmt = ["%d"] + (["%.6f"] * 9 + ["%.6g"] + ["%.3f"] * 3 + ["%.6g"]) * N_ORIENTED + (["%.3f"] * 3 + ["%.6g"]) * 4
    buf = io.StringIO()
    np.savetxt(buf, table, fmt=fmt, delimiter=",", newline=",\n")    # every line ends "...,<last>,\n"
    return buf.getvalue()


def write(episodes: Sequence[Episode], root: Path, *, vocabulary: Sequence[str] = LABELS,
          **options: object) -> None:
    """Write CAD60-layout episodes as ``data<k>/activityLabel.txt`` and ``data<k>/<id>.txt`` under ``root``;
    each episode's ``labels["action"]`` must be in ``vocabulary`` (CAD-60's names by default).

    Subjects named ``Person<k>`` go to ``data<k>``; any others are numbered in sorted order. Ids that are not
    10 digits (``meta["sequence_id"]`` is tried first) are replaced by a running 10-digit number. Orientations
    and their confidences come from ``meta`` where present (identity and 1 otherwise); position confidence from
    ``Episode.confidence`` (1 where absent). No options are accepted.
    """
    if options:
        raise DatasetError(f"cad60.write takes no options, got {sorted(options)}")
    root = Path(root)
    subjects = sorted({e.subject for e in episodes})
    numbers: dict[str, int] = {}
    free = iter(k for k in range(1, 10_000) if f"Person{k}" not in subjects)
    for s in subjects:
        m = re.match(r"^Person(\d+)$", s)
        numbers[s] = int(m.group(1)) if m else next(free)
    by_folder: dict[int, list[str]] = {}
    counter = 0
    used: set[str] = set()
    for ep in episodes:
        if ep.skeleton.name != CAD60.name or ep.joints3d is None or ep.joints3d.shape[1:] != (N_JOINTS, 3):
            raise DatasetError(f"episode {ep.id!r}: expected joints3d (T, 15, 3) in the cad60 layout")
        activity = ep.labels.get("action", "")
        if activity not in vocabulary:
            raise DatasetError(f"episode {ep.id!r}: unknown activity {activity!r}; expected one of "
                               f"{', '.join(vocabulary)}")
        seq = str(ep.meta.get("sequence_id", ep.id))
        while not _ID.match(seq) or seq in used:
            counter += 1
            seq = f"{counter:010d}"
        used.add(seq)
        folder = root / f"data{numbers[ep.subject]}"
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{seq}.txt").write_text(_format_lines(ep) + "END\n")
        by_folder.setdefault(numbers[ep.subject], []).append(f"{seq},{activity},")
    for k, lines in by_folder.items():
        (root / f"data{k}" / "activityLabel.txt").write_text("\n".join(lines) + "\nEND\n")
