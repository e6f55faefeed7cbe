"""KARD, the Kinect Activity Recognition Dataset (Gaglio, Lo Re, Morana, IEEE THMS 2014): 18 activities x 10
subjects x 3 repetitions, Kinect v1 (OpenNI) skeletons of 15 joints, in the layout of the dataset's readme.

On disk (``<root>``, searched recursively, so the archive's own folder nesting may stay as it is)::

    aAA_sSS_eNN_realworld.txt   15 lines per frame, "x y z" (whitespace-separated floats), real-world mm
    aAA_sSS_eNN_screen.txt      15 lines per frame, "u v depth": pixels of the 640x480 image, depth in mm
    aAA_sSS_eNN.mp4             640x480 RGB video (optional; read lazily through OpenCV)
    aAA_sSS_eNN_depthmaps.txt   depth maps (not read)

``AA`` is the activity 01-18, ``SS`` the subject, ``NN`` the repetition. Line order within a frame block:
Head, Neck, RightShoulder, RightElbow, RightHand, LeftShoulder, LeftElbow, LeftHand, Torso, RightHip, RightKnee,
RightFoot, LeftHip, LeftKnee, LeftFoot (bench.geometry.skeletons.KARD15).

Units at load: realworld mm → metres (OpenNI axes kept: x right, y up, z away from the sensor); screen u, v
stay pixels and go to ``Episode.joints2d (T, 1, 15, 3)`` with a visibility (2 inside the 640x480 image with a
positive depth, 1 otherwise); screen depth mm → metres in ``meta["screen_depth"] (T, 15)``.
30 fps nominal (Kinect v1); one user measured about 25 fps from the videos, which is unverified.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Callable, Iterator, Mapping, Sequence

import numpy as np

from bench.core import decimal_text, safe_io
from bench.datasets.base import Dataset, SplitProtocol, leave_one_subject_out, random_fraction_split
from bench.core.errors import DatasetError
from bench.geometry.skeletons import KARD15
from bench.core.types import Episode

__all__ = ["KARD", "ACTIVITIES", "FPS", "IMAGE_SIZE", "parse_take_name", "read_joint_file", "write"]

FPS = 30.0                         # nominal; see the module docstring
IMAGE_SIZE = (640, 480)            # width, height of the screen coordinates
LINES_PER_FRAME = 15
ACTIVITIES = ("Horizontal arm wave", "High arm wave", "Two hand wave", "Catch Cap", "High throw", "Draw X",
              "Draw Tick", "Toss Paper", "Forward Kick", "Side Kick", "Take Umbrella", "Bend", "Hand Clap", "Walk",
              "Phone Call", "Drink", "Sit down", "Stand up")
_FILE = re.compile(r"^a(\d{2})_s(\d{2})_e(\d{2})_(realworld|screen)\.txt$")
_TAKE = re.compile(r"^a(\d{2})_s(\d{2})_e(\d{2})$")


def parse_take_name(name: str, path: Path | None = None) -> tuple[int, int, int]:
    """``a04_s03_e02`` → (activity 4, subject 3, repetition 2); activities must be 1..18.

    >>> parse_take_name("a04_s03_e02")
    (4, 3, 2)
    """
    m = _TAKE.match(name)
    if not m:
        raise DatasetError(f"expected a take name like a04_s03_e02, got {name!r}", path=path)
    a, s, e = (int(g) for g in m.groups())
    if not 1 <= a <= len(ACTIVITIES):
        raise DatasetError(f"activity a{a:02d} in {name!r} is outside a01..a18", path=path)
    if s < 1 or e < 1:
        raise DatasetError(f"subject and repetition in {name!r} start at 1 (s01, e01)", path=path)
    return a, s, e


def _parse_lines_slowly(path: Path, lines: Sequence[bytes]) -> np.ndarray:
    """The slow path, line by line: raise naming the first bad line, or return ``(L, 3)`` if there is none.

    Only runs once the fast path has refused the file (a bad line, or whitespace other than single spaces).
    """
    rows = []
    for i, raw in enumerate(lines):
        fields = raw.split()
        if len(fields) != 3:
            what = "an empty line" if not fields else f"{len(fields)} values"
            raise DatasetError(f"expected 3 whitespace-separated floats, found {what}", path=path, line=i + 1)
        row = []
        for k, f in enumerate(fields):
            try:
                v = float(f)
            except ValueError:
                raise DatasetError(f"expected a float in column {k + 1}, found {f.decode(errors='replace')!r}",
                                   path=path, line=i + 1) from None
            if not np.isfinite(v):
                raise DatasetError(f"expected a finite float in column {k + 1}, found {f.decode()!r}",
                                   path=path, line=i + 1)
            row.append(v)
        rows.append(row)
    return np.asarray(rows, dtype=np.float64).reshape(len(rows), 3)


def _parse_lines_fast(data: bytes, end: int) -> np.ndarray | None:
    """The lines ``data[:end]`` (each ending in a newline) -> ``(L, 3)`` float64, or None where the slow path must
    look.

    Whole-file checks: every line is three fields and single spaces (CR LF endings taken as LF); each field is then
    read as the slow path reads it (:mod:`bench.core.decimal_text` for the decimals at once, ``float`` for the
    rest), finite. Any miss (tabs, double spaces, a bad field) returns None.
    """
    buf = decimal_text.padded_lines(data, end)
    ends = np.flatnonzero(buf <= ord(" "))                     # (3L,) every space, newline or control byte
    lines = len(ends) // 3
    # L newlines, each the third separator of its line, and 2L spaces: so the others are the spaces
    if (not lines or len(ends) % 3 or np.count_nonzero(buf == ord(" ")) != 2 * lines
            or not (buf.take(ends[2::3]) == ord("\n")).all()):
        return None
    starts = decimal_text.token_starts(ends)
    values = decimal_text.parse_or_none(buf, starts, ends, float)
    return None if values is None else values.reshape(-1, 3)


def read_joint_file(path: Path) -> np.ndarray:
    """A ``_realworld.txt`` or ``_screen.txt`` file → ``(F, 15, 3)`` float64 in the file's own units.

    Strict: every line holds exactly 3 floats and the line count is a multiple of 15 (trailing blank lines at
    the end of the file are allowed). Well-formed files are checked and parsed whole-file at once
    (:func:`_parse_lines_fast`); the line-by-line scan runs only when that refuses the file, to name the bad line
    (or to read unusual whitespace).
    """
    data = safe_io.read_bytes(path, kind="text")
    n = decimal_text.stripped_length(data)
    if not n:
        raise DatasetError("expected 15 lines of 3 floats per frame, found an empty file", path=path)
    if data[n:n + 1] != b"\n":
        data = data[:n] + b"\n"                               # the lines are data.rstrip() + b"\n"
    values = _parse_lines_fast(data, n + 1)
    if values is None:
        values = _parse_lines_slowly(path, data[:n + 1].split(b"\n")[:-1])
    lines = len(values)
    if lines % LINES_PER_FRAME:
        first = lines - lines % LINES_PER_FRAME + 1
        raise DatasetError(f"expected 15 lines per frame (a multiple of 15), found {lines} lines: the last frame, "
                           f"from line {first}, has only {lines % LINES_PER_FRAME}", path=path, line=lines)
    return values.reshape(-1, LINES_PER_FRAME, 3)


def _video_reader(path: Path) -> Callable[[], Iterator[np.ndarray]]:
    """A lazy reader of the take's RGB video, yielding BGR ``(480, 640, 3)`` uint8 frames."""

    def frames() -> Iterator[np.ndarray]:
        try:
            import cv2
        except ImportError:
            raise ImportError("reading KARD videos needs OpenCV: pip install 'hri-bench[vision]'") from None
        cap = cv2.VideoCapture(str(path))
        if not cap.isOpened():
            raise DatasetError("expected a video OpenCV can open", path=path)
        try:
            while True:
                ok, img = cap.read()
                if not ok:
                    return
                yield img
        finally:
            cap.release()

    return frames


def _visibility(screen: np.ndarray) -> np.ndarray:
    """``(T, 15, 3)`` u, v, depth → ``(T, 15)`` visibility: 2 inside the image with depth > 0, else 1."""
    u, v, d = screen[..., 0], screen[..., 1], screen[..., 2]
    inside = (u >= 0) & (u < IMAGE_SIZE[0]) & (v >= 0) & (v < IMAGE_SIZE[1]) & (d > 0)
    return np.where(inside, 2.0, 1.0)


class KARD(Dataset):
    """KARD: 18 activities, 10 subjects, 3 repetitions; 15-joint Kinect v1 skeletons (real; Mendeley Data)."""

    name = "kard"
    tasks = ("action", "joint-angles")
    description = "KARD Kinect skeletons of 18 activities (15 joints, 30 fps nominal, mm -> m, screen px)"

    def _load(self) -> list[Episode]:
        takes: dict[str, dict[str, Path]] = {}
        for path in sorted(self.root.rglob("*.txt")):
            if not path.name.endswith(("_realworld.txt", "_screen.txt")):
                continue                                   # depth maps, readmes
            m = _FILE.match(path.name)
            if not m:
                raise DatasetError("expected a file name aAA_sSS_eNN_realworld.txt or aAA_sSS_eNN_screen.txt "
                                   "(two digits each)", path=path)
            take = path.name.rsplit("_", 1)[0]
            parse_take_name(take, path)
            kind = m.group(4)
            if kind in takes.get(take, {}):
                raise DatasetError(f"take {take} has two {kind} files (the other is {takes[take][kind]})", path=path)
            takes.setdefault(take, {})[kind] = path
        if not takes:
            raise DatasetError("expected aAA_sSS_eNN_realworld.txt files (searched recursively), found none",
                               path=self.root)
        episodes = []
        for take in sorted(takes):
            files = takes[take]
            if "realworld" not in files:
                raise DatasetError(f"take {take} has a screen file but no {take}_realworld.txt", path=files["screen"])
            a, s, e = parse_take_name(take)
            world = read_joint_file(self._read(files["realworld"]))          # (T, 15, 3) mm
            joints2d = None
            meta: dict[str, object] = {"activity_id": a, "repetition": e, "realworld_file": files["realworld"].name,
                                       "axes": "OpenNI real-world: x right, y up, z away from the sensor",
                                       "fps_note": "30 fps nominal; ~25 fps measured by one user (unverified)"}
            if "screen" in files:
                screen = read_joint_file(self._read(files["screen"]))         # (T, 15, 3) px, px, mm
                if screen.shape != world.shape:
                    raise DatasetError(f"expected as many frames as {files['realworld'].name} ({world.shape[0]}), "
                                       f"found {screen.shape[0]}", path=files["screen"])
                joints2d = np.concatenate([screen[..., :2], _visibility(screen)[..., None]], axis=-1)[:, None]
                meta["screen_depth"] = screen[..., 2] / 1000.0                # (T, 15) mm -> m
            video = files["realworld"].with_name(f"{take}.mp4")
            episodes.append(Episode(
                id=take, dataset=self.name, subject=f"s{s:02d}", fps=FPS, skeleton=KARD15,
                labels={"action": ACTIVITIES[a - 1]}, joints3d=world / 1000.0,           # (T, 15, 3) mm -> m
                joints2d=joints2d, frames=_video_reader(video) if video.is_file() else None, meta=meta,
            ))
        return episodes

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        loso = leave_one_subject_out()
        return {
            "loso": SplitProtocol("loso", "leave-one-subject-out: one fold per subject s01..s10", loso.folds),
            "random-75-25": random_fraction_split(
                "random-75-25", "seeded 75/25 split of takes, stratified by activity (paper 003 states a 75/25 "
                "split for its own data and no protocol for KARD; split per take, never per window)",
                test_fraction=0.25, seed=0, stratify="action"),
        }


# -- writer -----------------------------------------------------------------------------------------------------

def _lines(values: np.ndarray) -> str:
    """``(T, 15, 3)`` → 15·T lines of three floats (8 significant digits, like the release's float32 text)."""
    flat = values.reshape(-1, 3)
    if not np.isfinite(flat).all():
        raise DatasetError("KARD files cannot hold NaN or inf values")
    return "".join(f"{x:.8g} {y:.8g} {z:.8g}\n" for x, y, z in flat.tolist())


def write(episodes: Sequence[Episode], root: Path, **options: object) -> None:
    """Write KARD15 episodes as ``aAA_sSS_eNN_realworld.txt`` (and ``_screen.txt`` where ``joints2d`` is set).

    The activity number comes from ``labels["action"]``; the subject from ``sNN`` subjects (others are numbered
    in sorted order after them); the repetition from ``meta["repetition"]`` or an ``aAA_sSS_eNN`` id, else the
    next free one. Screen depth is ``meta["screen_depth"]`` (m) where present, else the real-world z. No options.
    """
    if options:
        raise DatasetError(f"kard.write takes no options, got {sorted(options)}")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    subjects = sorted({e.subject for e in episodes})
    numbers = {s: int(s[1:]) for s in subjects if re.match(r"^s\d+$", s)}
    spare = iter(k for k in range(1, 100) if k not in numbers.values())
    for s in subjects:
        if s not in numbers:
            numbers[s] = next(spare)
    taken: set[tuple[int, int, int]] = set()
    for ep in episodes:
        if ep.skeleton.name != KARD15.name or ep.joints3d is None or ep.joints3d.shape[1:] != (LINES_PER_FRAME, 3):
            raise DatasetError(f"episode {ep.id!r}: expected joints3d (T, 15, 3) in the kard15 layout")
        action = ep.labels.get("action", "")
        if action not in ACTIVITIES:
            raise DatasetError(f"episode {ep.id!r}: unknown activity {action!r}; expected one of {', '.join(ACTIVITIES)}")
        a, s = ACTIVITIES.index(action) + 1, numbers[ep.subject]
        rep = ep.meta.get("repetition")
        if rep is None and _TAKE.match(ep.id):
            rep = parse_take_name(ep.id)[2]
        e = int(rep) if rep is not None else 1
        while (a, s, e) in taken:
            if rep is not None:
                raise DatasetError(f"episode {ep.id!r}: take a{a:02d}_s{s:02d}_e{e:02d} written twice")
            e += 1
        taken.add((a, s, e))
        take = f"a{a:02d}_s{s:02d}_e{e:02d}"
        (root / f"{take}_realworld.txt").write_text(_lines(np.asarray(ep.joints3d) * 1000.0))
        if ep.joints2d is not None:
            uv = np.asarray(ep.joints2d)[:, 0, :, :2]                                 # (T, 15, 2) px
            depth = np.asarray(ep.meta.get("screen_depth", np.asarray(ep.joints3d)[..., 2]))
            (root / f"{take}_screen.txt").write_text(_lines(np.concatenate([uv, depth[..., None] * 1000.0], -1)))
