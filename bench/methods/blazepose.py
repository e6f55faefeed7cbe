"""MediaPipe BlazePose (full) as the real pretrained 2D keypoint reference, run offline from the bundled model.

BlazePose (Bazarevsky et al., "BlazePose: On-device Real-time Body Pose tracking", CVPR-W 2020) is a two-stage
detector-tracker: a person detector proposes an ROI, a landmark network regresses 33 keypoints in it, and in a
video the next ROI comes from the previous frame's landmarks instead of the detector. This wrapper runs the
MediaPipe Tasks ``PoseLandmarker`` on the bundle ``models/pose_landmarker_full.task`` (sha256 98cef037…8468340,
Apache-2.0; see models/SOURCE.md), nothing is downloaded.

Top-down, as the keypoints2d task's protocol gives every method the ground-truth person boxes: for each box, a
square crop of side ``box_margin x`` the box's longer side, centred on the box (zero padding outside the image),
is resampled to ``crop_size²`` px and passed to the landmarker with ``num_poses=1``; the normalised landmarks
are mapped back to image pixels (``x = x0 + u · side``). Running mode: IMAGE for still images (``fps == 0`` or one
frame); VIDEO for clips, with one landmarker per track (``Episode.track_ids``; the slot where there are none),
so MediaPipe's landmark-to-ROI tracking follows that person's crop from frame to frame, timestamps
``round(1000 t / fps)`` ms.

Outputs: the 33 landmarks map to COCO-17 through ``BLAZEPOSE33.maps["coco17"]`` (models/SOURCE.md), then to the
dataset's layout through that layout's ``maps["coco17"]`` (MPII-16, PoseTrack-17): joints with no COCO
counterpart (MPII's pelvis, thorax, upper neck, head top; PoseTrack's head bottom / head top) are NaN, so they
count as misses. Keypoint score = the landmark's ``visibility``. Person score = mean ``presence`` of the 33
landmarks x mean visibility of the mapped keypoints above ``keypoint_score_thr`` (MMPose's top-down rescoring,
``score_mode='bbox_keypoint'`` with a box score of 1 for GT boxes). A box in which the landmarker finds no pose
gives NaN keypoints and a NaN score (a miss).
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import weakref
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.methods.base import Method
from bench.datasets.frames import iter_frames
from bench.core.errors import ConfigError, MethodError
from bench.geometry.skeletons import BLAZEPOSE33, coco17_to_layout
from bench.core.types import Episode, Prediction
from bench.core.paths import REPO_ROOT

__all__ = ["BlazePose", "BlazePoseConfig", "crop_square"]

_REPO = REPO_ROOT
_MODES = ("auto", "image", "video")
_TO_COCO = np.asarray(BLAZEPOSE33.maps["coco17"])                  # (17,) BlazePose index of each COCO joint


@dataclass(frozen=True, slots=True)
class BlazePoseConfig:
    """BlazePose (full) through MediaPipe Tasks; the model is fixed, so there is no small/full split."""

    model_path: str = "models/pose_landmarker_full.task"  # the Tasks bundle; relative paths from the repo root
    box_margin: float = 1.25           # crop side / longer side of the person box (HRNet/MMPose's 1.25 padding)
    crop_size: int = 256               # px; the square crop is resampled to this before MediaPipe sees it
    running_mode: str = "auto"         # "auto" (IMAGE for stills, VIDEO per track for clips), "image", "video"
    min_pose_detection_confidence: float = 0.5   # MediaPipe's defaults
    min_pose_presence_confidence: float = 0.5
    min_tracking_confidence: float = 0.5
    keypoint_score_thr: float = 0.2    # keypoints below this do not enter the person score (MMPose's 0.2)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.box_margin) and self.box_margin >= 1.0):
            raise ConfigError(f"blazepose box_margin must be >= 1 (crop side / box side), got {self.box_margin!r}")
        if int(self.crop_size) < 64:
            raise ConfigError(f"blazepose crop_size must be >= 64 px, got {self.crop_size!r}")
        if self.running_mode not in _MODES:
            raise ConfigError(f"blazepose running_mode must be one of {_MODES}, got {self.running_mode!r}")
        for name in ("min_pose_detection_confidence", "min_pose_presence_confidence", "min_tracking_confidence",
                     "keypoint_score_thr"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"blazepose {name} must be in [0, 1], got {v!r}")

    def resolved_model_path(self) -> Path:
        """The bundle file; a relative path is looked up under the repository root, then the working directory."""
        p = Path(self.model_path).expanduser()
        candidates = [p] if p.is_absolute() else [_REPO / p, Path.cwd() / p]
        for c in candidates:
            if c.is_file():
                return c
        raise ConfigError(f"BlazePose model bundle not found: expected {candidates[0]} (the MediaPipe Tasks file "
                          "pose_landmarker_full.task, see models/SOURCE.md); set model_path= to its location")


def _mediapipe() -> tuple[Any, Any, Any]:
    os.environ.setdefault("GLOG_minloglevel", "2")   # MediaPipe's C++ log noise (alignment, NORM_RECT warnings)
    if sys.modules.get("mediapipe") is None:
        # The first import runs in a short-lived thread: something in MediaPipe's import keeps the importing
        # stack's frames alive, which would pin our callers' locals (images, predictions, landmarkers) until exit.
        failed: list[ImportError] = []

        def load() -> None:
            try:
                import mediapipe
                import mediapipe.tasks.python.vision  # noqa: F401
            except ImportError as exc:
                failed.append(exc)

        worker = threading.Thread(target=load, name="mediapipe-import", daemon=True)
        worker.start()
        worker.join()
        if failed:
            raise ConfigError(f"the blazepose method needs MediaPipe ({failed[0]}): pip install "
                              "'hri-bench[mediapipe]' (mediapipe>=0.10.21; keep opencv-python-headless as the one "
                              "OpenCV, see models/SOURCE.md)") from None
    import mediapipe as mp
    from mediapipe.tasks.python import BaseOptions, vision

    return mp, vision, BaseOptions


def crop_square(img: np.ndarray, box: np.ndarray, margin: float, size: int) -> tuple[np.ndarray, float, float, float]:
    """The square crop of ``box`` (x, y, w, h px) with ``margin``, zero-padded, resampled to ``(size, size, 3)``.

    Returns ``(crop, x0, y0, side)``: crop pixel coordinate ``u * size`` (``u`` in [0, 1]) is image coordinate
    ``x0 + u * side`` (same for y).
    """
    import cv2

    x, y, w, h = (float(v) for v in box)
    side_px = max(1, round(margin * max(w, h)))
    x0 = round(x + w / 2 - side_px / 2)
    y0 = round(y + h / 2 - side_px / 2)
    hh, ww = img.shape[:2]
    patch = np.zeros((side_px, side_px, 3), np.uint8)
    xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + side_px, ww), min(y0 + side_px, hh)
    if xb > xa and yb > ya:
        patch[ya - y0:yb - y0, xa - x0:xb - x0] = img[ya:yb, xa:xb]
    interp = cv2.INTER_AREA if side_px > size else cv2.INTER_LINEAR
    return cv2.resize(patch, (size, size), interpolation=interp), float(x0), float(y0), float(side_px)




_NATIVE_LOGS = "BENCH_NATIVE_LOGS"     # set to 1 to see MediaPipe's and LiteRT's own log lines
_told = [False]                        # the one-line summary is printed once per process


@contextmanager
def _native_logs_set_aside():
    """MediaPipe's C++ runtime writes its INFO and WARNING lines (about 80 per model load: "Sparsity tensors may
    not yet be fully supported", XNNPACK, alignment notes) straight to file descriptor 2. While the block runs
    they go to a temporary file; afterwards one line says how many there were and how to see them. Python's own
    errors still surface as exceptions."""
    if os.environ.get(_NATIVE_LOGS):
        yield
        return
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            n = sum(1 for _ in sink)
    if n and not _told[0]:
        _told[0] = True
        print(f"blazepose: MediaPipe's runtime logged {n} INFO/WARNING lines (set aside; {_NATIVE_LOGS}=1 shows "
              "them)", file=sys.stderr)


def _close_quietly(landmarker: Any) -> None:
    """Close a landmarker with its runtime's teardown lines ("DestroyAccelerator") set aside too."""
    with _native_logs_set_aside():
        landmarker.close()


class BlazePose(Method):
    """MediaPipe BlazePose (full), top-down in each person box; real pretrained weights, no training."""

    name = "blazepose"
    version = "1"
    exact_numerics = False   # a float32 network (TFLite kernels chosen per CPU)
    tasks = ("keypoints2d",)
    Config = BlazePoseConfig

    # ------------------------------------------------------------------------------------------- MediaPipe

    def _landmarker(self, video: bool) -> Any:
        _, vision, BaseOptions = _mediapipe()
        c = self.config
        opts = vision.PoseLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=str(c.resolved_model_path())),
            running_mode=vision.RunningMode.VIDEO if video else vision.RunningMode.IMAGE, num_poses=1,
            min_pose_detection_confidence=c.min_pose_detection_confidence,
            min_pose_presence_confidence=c.min_pose_presence_confidence,
            min_tracking_confidence=c.min_tracking_confidence)
        return vision.PoseLandmarker.create_from_options(opts)

    def _mp_image(self, crop_bgr: np.ndarray) -> Any:
        mp = _mediapipe()[0]
        rgb = np.ascontiguousarray(crop_bgr[:, :, ::-1])
        return mp.Image(image_format=mp.ImageFormat.SRGB, data=rgb)

    def _person(self, result: Any, x0: float, y0: float, side: float) -> tuple[np.ndarray, float]:
        """COCO-17 ``(17, 3)`` x, y px and visibility, and the person score, from one landmarker result."""
        if not result.pose_landmarks:
            return np.full((17, 3), np.nan), float("nan")
        lms = result.pose_landmarks[0]
        arr = np.array([[lm.x, lm.y, lm.visibility if lm.visibility is not None else np.nan,
                         lm.presence if lm.presence is not None else np.nan] for lm in lms])   # (33, 4)
        coco = np.empty((17, 3))
        coco[:, 0] = x0 + arr[_TO_COCO, 0] * side
        coco[:, 1] = y0 + arr[_TO_COCO, 1] * side
        coco[:, 2] = arr[_TO_COCO, 2]
        vis = coco[:, 2][coco[:, 2] >= self.config.keypoint_score_thr]
        presence = float(np.nanmean(arr[:, 3])) if np.isfinite(arr[:, 3]).any() else 1.0
        return coco, presence * (float(vis.mean()) if vis.size else 0.0)

    def _video_mode(self, ep: Episode) -> bool:
        mode = self.config.running_mode
        if mode == "auto":
            return ep.fps > 0 and ep.num_frames > 1
        if mode == "video" and not ep.fps > 0:
            raise ConfigError(f"blazepose running_mode='video' needs a frame rate; episode {ep.id!r} has fps "
                              f"{ep.fps}")
        return mode == "video"

    # ------------------------------------------------------------------------------------------- Method API

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        image_lm = None
        out = []
        with _native_logs_set_aside():
            try:
                for ep in episodes:
                    if self._video_mode(ep):
                        out.append(self._predict_episode(ep, None))
                    else:
                        image_lm = image_lm or self._landmarker(video=False)
                        out.append(self._predict_episode(ep, image_lm))
            finally:
                if image_lm is not None:
                    image_lm.close()
        return out

    def _predict_episode(self, ep: Episode, image_lm: Any) -> Prediction:
        # the boxes give the frame count: a caller may hide the GT joints (the pose tracker does)
        t_n = ep.boxes.shape[0] if ep.boxes is not None else ep.num_frames
        boxes = (np.asarray(ep.boxes, dtype=np.float64) if ep.boxes is not None else np.zeros((t_n, 0, 4)))
        p_n = boxes.shape[1]
        coco = np.full((t_n, p_n, 17, 3), np.nan)
        scores = np.full((t_n, p_n), np.nan)
        valid = np.isfinite(boxes).all(-1) & (boxes[..., 2] > 0) & (boxes[..., 3] > 0)   # (T, P)
        if valid.any():
            if ep.frames is None:
                raise MethodError(f"episode {ep.id!r} has no frames; blazepose needs images")
            tracks: dict[Any, Any] = {}
            size = int(self.config.crop_size)
            try:
                for t, img in enumerate(iter_frames(ep.frames, f"episode {ep.id!r}")):
                    if t >= t_n:
                        break
                    for p in np.flatnonzero(valid[t]):
                        crop, x0, y0, side = crop_square(img, boxes[t, p], self.config.box_margin, size)
                        image = self._mp_image(crop)
                        if image_lm is not None:
                            result = image_lm.detect(image)
                        else:
                            tid = ep.track_ids[t, p] if ep.track_ids is not None else -1
                            key = ("track", int(tid)) if tid >= 0 else ("slot", int(p))
                            if key not in tracks:
                                tracks[key] = self._landmarker(video=True)
                            result = tracks[key].detect_for_video(image, round(1000.0 * t / float(ep.fps)))
                        coco[t, p], scores[t, p] = self._person(result, x0, y0, side)
            finally:
                for lm in tracks.values():
                    lm.close()
        joints = coco17_to_layout(coco, ep.skeleton)
        return Prediction(episode_id=ep.id, joints2d=joints, scores=scores)

    def latency_step(self, episode: Episode) -> Callable[[], object] | None:
        """One real-time step at batch 1: crop the first person box of the first frame and run the landmarker
        (IMAGE mode: detector + landmark network, the cost of a frame without a tracked ROI)."""
        if episode.frames is None:
            return None
        img = next(iter_frames(episode.frames, f"episode {episode.id!r}"))
        box = None
        if episode.boxes is not None and episode.boxes.shape[1]:
            b = np.asarray(episode.boxes[0], dtype=np.float64)
            ok = np.flatnonzero(np.isfinite(b).all(-1) & (b[:, 2] > 0) & (b[:, 3] > 0))
            box = b[ok[0]] if ok.size else None
        if box is None:
            box = np.array([0.0, 0.0, img.shape[1], img.shape[0]])
        with _native_logs_set_aside():
            lm = self._landmarker(video=False)
        margin, size = self.config.box_margin, int(self.config.crop_size)

        def step() -> object:
            crop, x0, y0, side = crop_square(img, box, margin, size)
            return self._person(lm.detect(self._mp_image(crop)), x0, y0, side)

        weakref.finalize(step, _close_quietly, lm)   # the landmarker lives as long as the step
        return step
