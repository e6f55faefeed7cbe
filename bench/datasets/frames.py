"""Lazy frame readers for ``Episode.frames``: image files or one video, decoded through OpenCV on demand.

An adapter builds a reader at load time from file names only; nothing is decoded until a method asks. Every
reader is a callable (what ``Episode.frames`` promises) and also a sequence::

    frames = episode.frames
    clip = frames()            # (T, H, W, 3) uint8 BGR, every frame at once (all frames must share one size)
    for img in frames: ...     # (H, W, 3) uint8 BGR, one frame at a time (constant memory)
    img = frames[3]            # (H, W, 3) one frame; len(frames) == T

Channel order is OpenCV's **BGR**, dtype ``uint8``; array row ``y`` and column ``x`` are the annotations' pixel
coordinates (x right, y down, origin at the image's top-left corner). A frame that cannot be decoded, or whose
size differs from the size the annotation file declares, is a :class:`DatasetError` naming the file.

OpenCV is imported on first decode, so loading annotations needs no OpenCV; without it the reader raises a
:class:`ConfigError` naming the ``vision`` extra.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

import numpy as np

from bench.core import safe_io
from bench.core.errors import ConfigError, DatasetError

__all__ = ["ImageFrames", "VideoFrames", "FrameSubset", "read_image", "probe_video", "iter_frames", "write_image",
           "write_video"]


def _cv2() -> Any:
    try:
        import cv2
    except ImportError:
        raise ConfigError("decoding frames needs OpenCV: pip install 'hri-bench[vision]'") from None
    return cv2


def _check_size(img: np.ndarray, size: tuple[int, int] | None, path: Path, what: str) -> np.ndarray:
    if size is not None and img.shape[:2] != tuple(size):
        raise DatasetError(f"{what}: expected {size[1]}x{size[0]} pixels (width x height, from the annotations), "
                           f"decoded {img.shape[1]}x{img.shape[0]}", path=path)
    return img


def read_image(path: str | Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """One image file as ``(H, W, 3)`` uint8 BGR; ``size = (H, W)`` is checked when given."""
    cv2 = _cv2()
    p = Path(path)
    try:
        raw = np.fromfile(p, dtype=np.uint8)  # np.fromfile + imdecode also copes with non-ASCII paths
    except OSError as exc:
        raise DatasetError(f"cannot read image ({exc.strerror or exc})", path=p) from None
    img = cv2.imdecode(raw, cv2.IMREAD_COLOR) if raw.size else None
    if img is None:
        raise DatasetError("expected an image OpenCV can decode (JPEG, PNG, ...), it is empty or corrupt", path=p)
    return _check_size(img, size, p, "image")


class ImageFrames:
    """Frames from image files, one file per frame, decoded lazily (see the module doc)."""

    __slots__ = ("paths", "sizes")

    def __init__(self, paths: Iterable[str | Path], sizes: Sequence[tuple[int, int] | None] | None = None):
        self.paths: tuple[Path, ...] = tuple(Path(p) for p in paths)          # (T,) one file per frame
        # (T,) expected (H, W) per frame from the annotation file, None where it declares none
        self.sizes: tuple[tuple[int, int] | None, ...] = tuple(sizes) if sizes is not None else (None,) * len(self.paths)
        if len(self.sizes) != len(self.paths):
            raise ValueError(f"expected one size per path, got {len(self.sizes)} sizes for {len(self.paths)} paths")

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, i: int) -> np.ndarray:
        return read_image(self.paths[i], self.sizes[i])                       # (H, W, 3) uint8 BGR

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(len(self.paths)):
            yield self[i]

    def __call__(self) -> np.ndarray:
        return _stack(iter(self), len(self), self.paths[0] if self.paths else Path("."))

    def __repr__(self) -> str:
        first = str(self.paths[0]) if self.paths else ""
        return f"ImageFrames({len(self)} files, first {first!r})"


def probe_video(path: str | Path) -> tuple[int, float, tuple[int, int]]:
    """``(frame count, fps, (H, W))`` from the container header (the count is the container's claim)."""
    cv2 = _cv2()
    p = Path(path)
    if not p.is_file():
        raise DatasetError("video file not found", path=p)
    cap = cv2.VideoCapture(str(p))
    try:
        if not cap.isOpened():
            raise DatasetError("expected a video OpenCV can open (mp4, avi, ...), it is unreadable", path=p)
        n = int(round(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        size = (int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)), int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)))
    finally:
        cap.release()
    return n, fps, size


class VideoFrames:
    """Frames ``indices`` (default: all) of one video file, decoded in order on demand (see the module doc).

    Iteration decodes sequentially from the start, which is exact for every codec; ``frames[i]`` seeks, which
    OpenCV's FFmpeg backend does exactly for the intra-coded and mp4v files this project writes.
    """

    __slots__ = ("path", "indices", "size")

    def __init__(self, path: str | Path, indices: Sequence[int] | None = None,
                 size: tuple[int, int] | None = None, num_frames: int | None = None):
        self.path = Path(path)
        self.size = size                                                       # expected (H, W), or None
        if indices is None:
            n = probe_video(self.path)[0] if num_frames is None else int(num_frames)
            indices = range(n)
        self.indices: tuple[int, ...] = tuple(int(i) for i in indices)        # (T,) frame numbers in the file

    def __len__(self) -> int:
        return len(self.indices)

    def _open(self) -> Any:
        cv2 = _cv2()
        if not self.path.exists():
            raise DatasetError("video file not found", path=self.path)
        safe_io.open_regular(self.path).close()      # a pipe or device would block the decoder
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise DatasetError("expected a video OpenCV can open (mp4, avi, ...), it is unreadable", path=self.path)
        return cap

    def __iter__(self) -> Iterator[np.ndarray]:
        if not self.indices:
            return
        cap = self._open()
        try:
            wanted = iter(self.indices)
            target = next(wanted)
            k = 0
            while True:
                ok, img = cap.read()
                if not ok:
                    raise DatasetError(f"expected at least {max(self.indices) + 1} frames, the video ends after {k}",
                                       path=self.path)
                while k == target:      # the same frame may be listed twice
                    yield _check_size(img, self.size, self.path, f"frame {k}")
                    try:
                        target = next(wanted)
                    except StopIteration:
                        return
                    if target < k:
                        raise ValueError("VideoFrames indices must be non-decreasing for sequential decoding")
                k += 1
        finally:
            cap.release()

    def __getitem__(self, i: int) -> np.ndarray:
        cv2 = _cv2()
        k = self.indices[i]
        cap = self._open()
        try:
            cap.set(cv2.CAP_PROP_POS_FRAMES, k)
            ok, img = cap.read()
        finally:
            cap.release()
        if not ok:
            raise DatasetError(f"cannot decode frame {k}", path=self.path)
        return _check_size(img, self.size, self.path, f"frame {k}")

    def __call__(self) -> np.ndarray:
        return _stack(iter(self), len(self), self.path)

    def __repr__(self) -> str:
        return f"VideoFrames({str(self.path)!r}, {len(self)} frames)"


def _stack(frames: Iterator[np.ndarray], n: int, path: Path) -> np.ndarray:
    out: np.ndarray | None = None
    for t, img in enumerate(frames):
        if out is None:
            out = np.empty((n, *img.shape), dtype=np.uint8)                    # (T, H, W, 3)
        elif img.shape != out.shape[1:]:
            raise DatasetError(f"frame {t} is {img.shape[1]}x{img.shape[0]} but frame 0 is "
                               f"{out.shape[2]}x{out.shape[1]}; iterate the reader to get frames of mixed sizes",
                               path=path)
        out[t] = img
    return np.zeros((0, 0, 0, 3), dtype=np.uint8) if out is None else out


class FrameSubset:
    """Some frames of a reader, in order (a streaming re-run's view: the frames the method starts on); read one
    at a time like the readers, or all at once."""

    def __init__(self, frames: object, index: Sequence[int]):
        self._frames, self._index = frames, [int(i) for i in index]
        self._all: Any = None

    def _get(self, i: int) -> np.ndarray:
        if isinstance(self._frames, (ImageFrames, VideoFrames, FrameSubset)):
            return self._frames[i]
        if self._all is None:                   # a callable giving the whole clip, or an in-memory sequence
            self._all = self._frames() if callable(self._frames) else self._frames
        return np.asarray(self._all[i])

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, k: int) -> np.ndarray:
        return self._get(self._index[k])

    def __iter__(self) -> Iterator[np.ndarray]:
        if isinstance(self._frames, VideoFrames) and self._index:     # decode in order, not a seek per frame
            wanted, last = set(self._index), self._index[-1]
            for t, img in enumerate(self._frames):
                if t in wanted:
                    yield img
                if t >= last:
                    return
            return
        yield from (self._get(i) for i in self._index)

    def __call__(self) -> np.ndarray:
        return np.stack(list(self))


def iter_frames(frames: object, what: str = "frames") -> Iterator[np.ndarray]:
    """The ``(H, W, 3)`` uint8 BGR images of an ``Episode.frames`` value, one at a time.

    Accepts a callable returning a ``(T, H, W, 3)`` array or an iterable of ``(H, W, 3)`` arrays (what writers
    receive from the simulator), a reader of this module, or such an array/iterable directly.
    """
    if isinstance(frames, (ImageFrames, VideoFrames, FrameSubset)):
        yield from frames
        return
    value = frames() if callable(frames) else frames
    if isinstance(value, np.ndarray):
        if value.ndim != 4 or value.shape[-1] != 3:
            raise ConfigError(f"{what}: expected frames of shape (T, H, W, 3), got {value.shape}")
        value = iter(value)
    if not isinstance(value, Iterable):
        raise ConfigError(f"{what}: expected a (T, H, W, 3) array or an iterable of (H, W, 3) images, "
                          f"got {type(value).__name__}")
    for t, img in enumerate(value):
        img = np.asarray(img)
        if img.ndim != 3 or img.shape[-1] != 3:
            raise ConfigError(f"{what}: frame {t} expected shape (H, W, 3), got {img.shape}")
        if img.dtype != np.uint8:
            raise ConfigError(f"{what}: frame {t} expected dtype uint8 (BGR 0..255), got {img.dtype}")
        yield img


def write_image(path: Path, img: np.ndarray, jpeg_quality: int = 95) -> None:
    """Write one ``(H, W, 3)`` uint8 BGR image; the suffix picks the codec (.jpg, .png)."""
    cv2 = _cv2()
    path.parent.mkdir(parents=True, exist_ok=True)
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if path.suffix.lower() in (".jpg", ".jpeg") else []
    ok, buf = cv2.imencode(path.suffix, img, params)
    if not ok:
        raise ConfigError(f"OpenCV could not encode {path.name}")
    buf.tofile(path)


def write_video(path: Path, images: Iterable[np.ndarray], fps: float, fourcc: str = "mp4v") -> tuple[int, tuple[int, int]]:
    """Write ``(H, W, 3)`` uint8 BGR images to one video; returns ``(frames written, (H, W))``.

    ``mp4v`` (MPEG-4 part 2) is the codec every OpenCV wheel can write; it is lossy, so pixel values come back
    within a few levels, not exactly.
    """
    cv2 = _cv2()
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    n, size = 0, (0, 0)
    try:
        for img in images:
            if writer is None:
                size = img.shape[:2]
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), float(fps), (size[1], size[0]))
                if not writer.isOpened():
                    raise ConfigError(f"OpenCV cannot write {fourcc!r} video to {path}")
            elif img.shape[:2] != size:
                raise ConfigError(f"{path.name}: frame {n} is {img.shape[1]}x{img.shape[0]}, frame 0 is "
                                  f"{size[1]}x{size[0]}; a video needs one size")
            writer.write(np.ascontiguousarray(img))
            n += 1
    finally:
        if writer is not None:
            writer.release()
    return n, size
