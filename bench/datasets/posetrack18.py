"""PoseTrack 2018 (Andriluka et al., CVPR 2018): multi-person pose tracking, one Episode per video.

On disk (``<root>`` = the release's ``posetrack_data/``)::

    annotations/val/<video>.json        one COCO-style file per video (the official layout), e.g.
                                        003418_mpii_test.json; images list every frame of the video
    annotations/<name>_val.json         or one combined COCO-style file (mmpose's posetrack18_val.json)
    images/val/<video>/<frame>.jpg      images[].file_name is relative to <root>
    videos/<clip>/{000000.jpg, ..., <clip>.mp4}
                                        unlabelled clips (the layout of mmpose's test fixture): frames only

Per-video files are read when ``annotations/<split>/`` holds any (``annotations="per-video"``), else the
combined file (``annotations="combined"``); both hold the same schema:

- images: ``id``, ``file_name``, ``vid_id``, ``frame_id``, ``is_labeled``, ``nframes``, optional ``width`` /
  ``height`` and ``ignore_regions_x`` / ``ignore_regions_y`` (polygons, one list of x and one of y each).
- annotations: ``image_id``, ``track_id``, ``keypoints`` 17 x [x, y, v], optional ``bbox`` [x, y, w, h],
  ``bbox_head`` [x, y, w, h], ``id``. PoseTrack's ``v`` is 1 for an annotated joint and 0 otherwise (it does not
  tell visible from occluded); values are kept as stored.

Joint layout :data:`POSETRACK17`: nose, head_bottom, head_top, left_ear, right_ear, then COCO's twelve limb
joints; its ``maps`` give COCO-17 (eyes have no counterpart) and MPII-16 (head_bottom = upper_neck).

After loading, per video (``T`` frames listed in the file, sorted by frame_id; ``P`` = most persons in a frame;
slot order is file order within each frame, identity is ``track_ids``)::

    joints2d  (T, P, 17, 3)  x, y pixels as stored, v in {0, 1}; empty slots NaN, NaN, 0
    track_ids (T, P)         int, -1 in empty slots
    boxes     (T, P, 4)      x, y, w, h pixels; NaN where empty or the file has no bbox
    head_boxes (T, P, 4)     xywh px from bbox_head (NaN where absent; PCKh head size is 0.6 x diagonal, as
                             poseval computes it)
    labelled  (T,)           bool from is_labeled
    meta      frame_ids (T,),
              image_ids (T,), ann_ids (T, P) (-1 empty), file_names (T,), vid_id, nframes (the video's length
              as declared), ignore_regions: per frame a tuple of (K, 2) polygons in pixels
    frames    lazy reader of the listed images: frames() -> (T, H, W, 3) uint8 BGR

Unlabelled clips are episodes with ``P = 0`` and ``labelled`` all False, frames from the jpgs (or the mp4
when a clip has no jpgs). PoseTrack files carry no frame rate: ``fps`` is ``fps=`` (default 30, what the
shipped clip's mp4 declares) and ``meta["fps_assumed"]`` is True, except for a clip whose mp4 states one.
The revision hashes the annotation files and the clips' files, not the labelled videos' images.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from bench.datasets.base import Dataset, SplitProtocol, single_split
from bench.datasets.coco import check_names, parse_images
from bench.datasets.frames import ImageFrames, VideoFrames, iter_frames, probe_video, write_image
from bench.core.errors import ConfigError, DatasetError
from bench.io.coco_json import read_json
from bench.io.posetrack_json import ignore_regions, json_int, json_numbers
from bench.geometry.skeletons import POSETRACK17
from bench.core.types import Episode

__all__ = ["PoseTrack18", "POSETRACK17", "write", "stack_persons", "DEFAULT_FPS"]

DEFAULT_FPS = 30.0

def stack_persons(frames: Sequence[Sequence[Mapping[str, Any]]], num_joints: int) -> dict[str, np.ndarray]:
    """Per-frame person records → padded arrays.

    ``frames[t]`` lists the persons of frame ``t``, each ``{"track_id": int, "keypoints": (J, 3), "bbox": (4,)
    or None, "bbox_head": (4,) or None, "id": int}``. Returns ``joints2d (T, P, J, 3)`` (empty slots NaN, NaN,
    0), ``track_ids (T, P)`` and ``ann_ids (T, P)`` (-1 empty), ``boxes`` and ``head_boxes (T, P, 4)`` (NaN).
    """
    t_n = len(frames)
    p_n = max((len(f) for f in frames), default=0)
    joints = np.full((t_n, p_n, num_joints, 3), np.nan)
    joints[..., 2] = 0.0
    tracks = np.full((t_n, p_n), -1, dtype=np.int64)
    ann_ids = np.full((t_n, p_n), -1, dtype=np.int64)
    boxes = np.full((t_n, p_n, 4), np.nan)
    heads = np.full((t_n, p_n, 4), np.nan)
    for t, persons in enumerate(frames):
        for p, rec in enumerate(persons):
            joints[t, p] = rec["keypoints"]
            tracks[t, p] = rec["track_id"]
            ann_ids[t, p] = rec.get("id", -1)
            if rec.get("bbox") is not None:
                boxes[t, p] = rec["bbox"]
            if rec.get("bbox_head") is not None:
                heads[t, p] = rec["bbox_head"]
    return {"joints2d": joints, "track_ids": tracks, "ann_ids": ann_ids, "boxes": boxes, "head_boxes": heads}


class PoseTrack18(Dataset):
    """PoseTrack 2018 pose tracking, one episode per video (real; research only)."""

    default_split = "val"

    name = "posetrack18"
    tasks = ("keypoints2d", "tracking")
    description = "PoseTrack18 multi-person pose tracking, one episode per video (17 joints, track ids)"

    def __init__(self, root: str | os.PathLike[str] | None = None, *, split: str = "val",
                 annotations: Literal["auto", "per-video", "combined"] = "auto", fps: float = DEFAULT_FPS,
                 clips: bool = True):
        super().__init__(root)
        if annotations not in ("auto", "per-video", "combined"):
            raise ConfigError(f"annotations must be 'auto', 'per-video' or 'combined', got {annotations!r}")
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ConfigError(f"fps must be a positive finite number, got {fps}")
        self.split_name = split
        self.annotations = annotations
        self.fps = float(fps)
        self.clips = clips           # also load the unlabelled clips under videos/

    def _annotation_files(self) -> list[Path]:
        per_video = sorted((self.root / "annotations" / self.split_name).glob("*.json"))
        if self.annotations == "per-video" or (self.annotations == "auto" and per_video):
            if not per_video:
                raise DatasetError("expected per-video *.json files", path=self.root / "annotations" / self.split_name)
            return per_video
        combined = sorted((self.root / "annotations").glob(f"*{self.split_name}*.json"))
        if len(combined) != 1:
            names = ", ".join(p.name for p in combined) or "none"
            raise DatasetError(f"expected annotations/{self.split_name}/<video>.json files or one combined "
                               f"annotations/*{self.split_name}*.json, found {names}", path=self.root / "annotations")
        return combined

    def _load(self) -> list[Episode]:
        episodes: list[Episode] = []
        if not (self.root / "annotations").is_dir():
            raise DatasetError("expected an annotations/ folder (per-video JSON under annotations/<split>/ or one "
                               "combined JSON); without it no frame is labelled", path=self.root)
        files = self._annotation_files()
        for path in files:
            episodes += self._videos(self._read(path))
        if self.clips:
            episodes += self._clips()
        ids = [e.id for e in episodes]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise DatasetError(f"video {dup[0]!r} appears in more than one annotation file", path=self.root)
        return episodes

    def _videos(self, path: Path) -> list[Episode]:
        data = read_json(path)
        if not isinstance(data, dict):
            raise DatasetError(f"expected a COCO-style object with images and annotations, found a JSON "
                               f"{type(data).__name__}", path=path)
        check_names(data, POSETRACK17.joints, path, hint=" (a COCO file? use the coco adapter)")
        images = parse_images(data, path, extra=("vid_id", "frame_id"))
        anns = data.get("annotations", [])
        if not isinstance(anns, list):
            raise DatasetError(f"'annotations': expected a list, found {type(anns).__name__}", path=path)
        by_image: dict[int, list[dict[str, Any]]] = {int(im["id"]): [] for im in images}
        for i, a in enumerate(anns):
            if not isinstance(a, dict):
                raise DatasetError(f"annotation {i}: expected a JSON object, found {type(a).__name__}", path=path)
            what = f"annotation {i}" + (f" (id {a['id']})" if "id" in a else "")
            for key in ("image_id", "track_id", "keypoints"):
                if key not in a:
                    raise DatasetError(f"{what}: missing key {key!r} (has {', '.join(map(repr, a))})", path=path)
            iid = json_int(a["image_id"], f"{what}: image_id", path)
            if iid not in by_image:
                raise DatasetError(f"{what}: image_id {iid} is not in 'images'", path=path)
            track = json_int(a["track_id"], f"{what}: track_id", path)
            if track < 0:
                raise DatasetError(f"{what}: track_id expected >= 0, found {track}", path=path)
            kp = json_numbers(a["keypoints"], 51, f"{what}: keypoints (17 x [x, y, v])", path).reshape(17, 3)
            if not np.isin(kp[:, 2], (0, 1, 2)).all():
                raise DatasetError(f"{what}: keypoint visibility expected 0, 1 or 2, found "
                                   f"{kp[~np.isin(kp[:, 2], (0, 1, 2)), 2][0]:g}", path=path)
            rec = {"track_id": track, "keypoints": kp, "id": json_int(a.get("id", -1), f"{what}: id", path)}
            for key in ("bbox", "bbox_head"):
                if a.get(key) is not None:
                    rec[key] = json_numbers(a[key], 4, f"{what}: {key} [x, y, w, h]", path)
            if any(r["track_id"] == track for r in by_image[iid]):
                raise DatasetError(f"{what}: track_id {track} appears twice in image {iid}", path=path)
            by_image[iid].append(rec)

        videos: dict[str, list[dict[str, Any]]] = {}
        for i, im in enumerate(images):
            json_int(im["frame_id"], f"images[{i}]: frame_id", path)
            if not isinstance(im["vid_id"], (str, int)) or isinstance(im["vid_id"], bool):
                raise DatasetError(f"images[{i}]: vid_id expected a string, found {im['vid_id']!r}", path=path)
            videos.setdefault(str(im["vid_id"]), []).append(im)
        episodes = []
        for vid, ims in videos.items():
            ims = sorted(ims, key=lambda im: im["frame_id"])
            fids = [im["frame_id"] for im in ims]
            if len(set(fids)) != len(fids):
                raise DatasetError(f"video {vid}: frame_id {next(f for f in fids if fids.count(f) > 1)} is listed "
                                   "twice", path=path)
            files = [self.root / im["file_name"] for im in ims]
            for im, f in zip(ims, files):
                if not f.is_file():
                    raise DatasetError(f"image file of image id {im['id']} (video {vid}) named in {path.name} not "
                                       "found", path=f)
            folders = {Path(im["file_name"]).parent.name for im in ims}
            arrays = stack_persons([by_image[int(im["id"])] for im in ims], 17)
            sizes = [(im["height"], im["width"]) if "height" in im and "width" in im else None for im in ims]
            labelled = np.array([bool(im.get("is_labeled", True)) for im in ims])
            nframes = ims[0].get("nframes", len(ims))
            episodes.append(Episode(
                id=folders.pop() if len(folders) == 1 else vid, dataset=self.name, subject="", fps=self.fps,
                skeleton=POSETRACK17,
                joints2d=arrays["joints2d"],                                  # (T, P, 17, 3) px, v in {0, 1}
                boxes=arrays["boxes"],                                        # (T, P, 4) xywh px
                track_ids=arrays["track_ids"],                                # (T, P), -1 empty
                frames=ImageFrames(files, sizes),
                head_boxes=arrays["head_boxes"], labelled=labelled,
                meta={"ann_ids": arrays["ann_ids"],
                      "frame_ids": np.array(fids, dtype=np.int64),
                      "image_ids": np.array([im["id"] for im in ims], dtype=np.int64),
                      "file_names": tuple(im["file_name"] for im in ims), "vid_id": vid, "nframes": nframes,
                      "ignore_regions": tuple(ignore_regions(im, f"image {im['id']}", path, poseval=False)
                                              for im in ims),
                      "fps_assumed": True, "annotation_file": path.name},
            ))
        return episodes

    def _clips(self) -> list[Episode]:
        out = []
        base = self.root / "videos"
        for folder in sorted(p for p in base.glob("*") if p.is_dir()) if base.is_dir() else []:
            jpgs = sorted(folder.glob("*.jpg"))
            mp4s = sorted(folder.glob("*.mp4"))
            fps, assumed = self.fps, True
            if mp4s:
                try:
                    n_video, video_fps, _ = probe_video(mp4s[0])
                    if video_fps > 0:
                        fps, assumed = video_fps, False
                except ConfigError:   # no OpenCV: keep the assumed rate, frames stay unreadable until installed
                    n_video = 0
            for f in (*jpgs, *mp4s):
                self._read(f)
            if jpgs:
                frames: ImageFrames | VideoFrames = ImageFrames(jpgs)
                t = len(jpgs)
            elif mp4s:
                if n_video <= 0:
                    raise DatasetError("expected a video with a frame count (or jpg frames beside it)", path=mp4s[0])
                frames, t = VideoFrames(mp4s[0], range(n_video)), n_video
            else:
                continue
            empty = stack_persons([[] for _ in range(t)], 17)
            out.append(Episode(
                id=folder.name, dataset=self.name, subject="", fps=fps, skeleton=POSETRACK17,
                joints2d=empty["joints2d"], boxes=empty["boxes"], track_ids=empty["track_ids"], frames=frames,
                head_boxes=empty["head_boxes"], labelled=np.zeros(t, dtype=bool),
                meta={"ann_ids": empty["ann_ids"], "frame_ids": np.arange(t), "vid_id": folder.name,
                      "nframes": t, "ignore_regions": ((),) * t, "fps_assumed": assumed, "unlabelled_clip": True,
                      "video_file": str(mp4s[0].relative_to(self.root)) if mp4s else None},
            ))
        return out

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        def labelled(eps: Sequence[Episode]) -> tuple[list[Episode], list[Episode]]:
            return [], [e for e in eps if not e.meta.get("unlabelled_clip")]

        def clips(eps: Sequence[Episode]) -> tuple[list[Episode], list[Episode]]:
            return [], [e for e in eps if e.meta.get("unlabelled_clip")]

        return {"val": single_split("val", "every annotated PoseTrack18 val video is a test video (no training; "
                                           "unlabelled clips left out)", labelled),
                "unlabelled": single_split("unlabelled", "the unlabelled clips under videos/ (inference and "
                                                         "latency only, nothing to score)", clips)}


def write(episodes: Sequence[Episode], root: Path, *, split: str = "val", jpeg_quality: int = 95) -> None:
    """Write episodes (``joints2d (T, P, 17, 3)`` in :data:`POSETRACK17` order, ``track_ids (T, P)``) as
    PoseTrack18 per-video files: ``annotations/<split>/<id>.json`` and ``images/<split>/<id>/<t:06d>.jpg``.

    Image ids follow PoseTrack's scheme ``1 VVVVVV TTTT`` when ``meta["vid_id"]`` (or the id's leading digits)
    is a number, else ``10^10 + 10^4 x video index + t``; ``frame_id`` equals the image id as in the release.
    ``meta`` labelled and head_boxes are kept where present. Every frame of ``frames`` is written.
    """
    root = Path(root)
    for i, ep in enumerate(episodes):
        if ep.joints2d is None or ep.joints2d.ndim != 4 or ep.joints2d.shape[2:] != (17, 3):
            shape = None if ep.joints2d is None else ep.joints2d.shape
            raise ConfigError(f"episode {ep.id!r}: PoseTrack needs joints2d of shape (T, P, 17, 3), got {shape}")
        if ep.frames is None:
            raise ConfigError(f"episode {ep.id!r} has no frames; the PoseTrack layout needs every image")
        t_n, p_n = ep.joints2d.shape[:2]
        tracks = np.asarray(ep.track_ids) if ep.track_ids is not None else np.tile(np.arange(p_n), (t_n, 1))
        vid = str(ep.meta.get("vid_id", ep.id.split("_")[0]))
        base = int(f"1{int(vid):06d}0000") if vid.isdigit() and len(vid) <= 6 else 10**10 + 10**4 * i
        labelled = np.asarray(ep.labelled if ep.labelled is not None else np.ones(t_n, dtype=bool))
        heads = ep.head_boxes
        images, anns = [], []
        n_written = 0
        for t, img in enumerate(iter_frames(ep.frames, f"episode {ep.id!r}")):
            if t >= t_n:
                raise ConfigError(f"episode {ep.id!r}: frames has more than the {t_n} frames of joints2d")
            iid = base + t
            file_name = f"images/{split}/{ep.id}/{t:06d}.jpg"
            write_image(root / file_name, img, jpeg_quality)
            images.append({"id": iid, "file_name": file_name, "vid_id": vid, "frame_id": iid, "nframes": t_n,
                           "is_labeled": bool(labelled[t]), "width": int(img.shape[1]), "height": int(img.shape[0]),
                           "ignore_regions_x": [], "ignore_regions_y": []})
            for p in range(p_n):
                if tracks[t, p] < 0:
                    continue
                kp = np.nan_to_num(np.asarray(ep.joints2d[t, p], dtype=np.float64), nan=0.0)
                rec: dict[str, Any] = {"id": iid * 100 + p, "image_id": iid, "category_id": 1,
                                       "track_id": int(tracks[t, p]), "keypoints": kp.reshape(-1).tolist(),
                                       "num_keypoints": int((kp[:, 2] > 0).sum()), "iscrowd": False, "scores": []}
                if ep.boxes is not None and np.isfinite(ep.boxes[t, p]).all():
                    rec["bbox"] = np.asarray(ep.boxes[t, p], dtype=np.float64).tolist()
                if heads is not None and np.isfinite(np.asarray(heads)[t, p]).all():
                    rec["bbox_head"] = np.asarray(heads, dtype=np.float64)[t, p].tolist()
                anns.append(rec)
            n_written += 1
        if n_written != t_n:
            raise ConfigError(f"episode {ep.id!r}: frames yielded {n_written} images for {t_n} frames of joints2d")
        data = {"categories": [{"supercategory": "person", "id": 1, "name": "person",
                                "keypoints": list(POSETRACK17.joints),
                                "skeleton": [[a + 1, b + 1] for a, b in POSETRACK17.edges]}],
                "images": images, "annotations": anns}
        out = root / "annotations" / split / f"{ep.id}.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(data, indent=1))
