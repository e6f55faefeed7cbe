"""The self-built dance set of paper 000 (He, 2026): dance videos with COCO-17 keypoints, track ids, the music
tempo (slow / fast) and the moves performed, in this project's own format (the paper's data is "available from
the corresponding author on reasonable request"; its layout is not published).

On disk (``<root>``)::

    annotations/*.json                  one or more COCO-keypoint files (below); usually annotations/dance.json
    images/<video_id>/<frame:06d>.jpg   frames as JPEG images (media "images"), or
    videos/<video_id>.mp4               one video per clip (media "video")

Each annotation file is standard COCO keypoint JSON (``categories`` with the 17 COCO keypoint names,
``images``, ``annotations``) plus:

- top-level ``videos``: ``[{id: str, nframes: int, fps: number, tempo: "slow"|"fast", subject: str,
  moves: [{move, start_frame, end_frame}], width, height, file_name?}]``. ``file_name`` (the mp4, relative to
  ``<root>``) is present for media "video" and absent for media "images". ``move`` is one of :data:`MOVES`;
  ``start_frame`` / ``end_frame`` are 0-based and **inclusive**; segments of one video do not overlap.
- per image: ``video_id`` (a ``videos[].id``) and ``frame_id`` (0-based index in the clip). Every frame
  ``0 .. nframes - 1`` of a video has exactly one image entry (a frame without people has no annotations);
  ``file_name`` is the JPEG, or the video's mp4 when the video has a ``file_name``.
- per annotation: ``track_id`` (int >= 0, unique within a frame, stable across the clip), with COCO's ``id``,
  ``image_id``, ``category_id``, ``keypoints`` 17 x [x, y, v] (v as COCO: 0, 1, 2), ``num_keypoints``,
  ``bbox`` [x, y, w, h], ``area``, ``iscrowd``.

The COCO part is read by :func:`bench.io.coco_json.parse_coco_keypoints_gt`, so the files also load in any
COCO tool (pycocotools ignores the extra keys).

After loading, one Episode per video (``T = nframes``, ``P`` = most persons in a frame, slots in file order
within each frame, identity in ``track_ids``)::

    joints2d  (T, P, 17, 3)  x, y pixels, v in {0, 1, 2}; empty slots NaN, NaN, 0
    track_ids (T, P)         int, -1 in empty slots
    boxes     (T, P, 4)      x, y, w, h pixels, NaN in empty slots
    labels    tempo, moves (comma-joined, first-seen order), category "dance"
    meta      moves: tuple of (move, start_frame, end_frame); frame_moves (T,) str, the move of each frame
              ("" between moves: what bench.metrics.curves.action_tracking_accuracy takes); image_ids (T,),
              ann_ids (T, P), area (T, P), media "images" | "video"
    frames    lazy reader: frames() -> (T, H, W, 3) uint8 BGR
    fps, subject from the video entry

The revision hashes the annotation files and (``hash_media=True``, the default) the images or videos, since
the set's frames are typically rendered and can change while the annotations do not.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from bench.datasets.base import Dataset, SplitProtocol, random_fraction_split, single_split
from bench.datasets.coco import check_names, check_visibility, parse_images
from bench.datasets.frames import ImageFrames, VideoFrames, iter_frames, write_image, write_video
from bench.datasets.posetrack18 import stack_persons
from bench.core.errors import ConfigError, DatasetError
from bench.io.coco_json import parse_coco_keypoints_gt, read_json
from bench.geometry.skeletons import COCO17
from bench.core.types import Episode

__all__ = ["Dance", "write", "MOVES", "TEMPOS"]

# The moves of DESIGN.md; paper 000 scores jump, spin and Thomas total spin (Figure 8).
MOVES = ("jump", "spin", "thomas_total_spin", "up_down", "box_step", "running_man")
TEMPOS = ("slow", "fast")


def _video(i: int, v: Any, path: Path) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise DatasetError(f"videos[{i}]: expected a JSON object, found {type(v).__name__}", path=path)
    for key in ("id", "nframes", "fps", "tempo", "subject", "moves"):
        if key not in v:
            raise DatasetError(f"videos[{i}]: missing key {key!r} (has {', '.join(map(repr, v))})", path=path)
    vid = v["id"]
    if not isinstance(vid, str) or not vid or "/" in vid:
        raise DatasetError(f"videos[{i}]: id expected a non-empty string without '/', found {vid!r}", path=path)
    what = f"video {vid!r}"
    n = v["nframes"]
    if not isinstance(n, int) or isinstance(n, bool) or n <= 0:
        raise DatasetError(f"{what}: nframes expected a positive integer, found {n!r}", path=path)
    fps = v["fps"]
    if not isinstance(fps, (int, float)) or isinstance(fps, bool) or not 0 < fps < float("inf"):
        raise DatasetError(f"{what}: fps expected a positive finite number, found {fps!r}", path=path)
    if v["tempo"] not in TEMPOS:
        raise DatasetError(f"{what}: tempo expected one of {', '.join(TEMPOS)}, found {v['tempo']!r}", path=path)
    if not isinstance(v["subject"], str):
        raise DatasetError(f"{what}: subject expected a string, found {v['subject']!r}", path=path)
    if not isinstance(v["moves"], list):
        raise DatasetError(f"{what}: moves expected a list of {{move, start_frame, end_frame}}", path=path)
    moves = []
    for k, m in enumerate(v["moves"]):
        if not isinstance(m, dict) or not {"move", "start_frame", "end_frame"} <= set(m):
            raise DatasetError(f"{what}: moves[{k}] expected {{move, start_frame, end_frame}}, found "
                               f"{json.dumps(m)[:60]}", path=path)
        if m["move"] not in MOVES:
            raise DatasetError(f"{what}: moves[{k}].move expected one of {', '.join(MOVES)}, found {m['move']!r}",
                               path=path)
        s, e = m["start_frame"], m["end_frame"]
        if not all(isinstance(x, int) and not isinstance(x, bool) for x in (s, e)) or not 0 <= s <= e < n:
            raise DatasetError(f"{what}: moves[{k}] expected integer frames 0 <= start_frame <= end_frame < "
                               f"nframes ({n}), found {s!r}..{e!r}", path=path)
        moves.append((m["move"], s, e))
    spans = sorted(moves, key=lambda m: m[1])
    for a, b in zip(spans, spans[1:]):
        if b[1] <= a[2]:
            raise DatasetError(f"{what}: move {b[0]!r} from frame {b[1]} overlaps {a[0]!r} ending at frame {a[2]}",
                               path=path)
    file_name = v.get("file_name")
    if file_name is not None and (not isinstance(file_name, str) or not file_name):
        raise DatasetError(f"{what}: file_name expected the video's path, found {file_name!r}", path=path)
    return {"id": vid, "nframes": n, "fps": float(fps), "tempo": v["tempo"], "subject": v["subject"],
            "moves": tuple(moves), "file_name": file_name, "width": v.get("width"), "height": v.get("height")}


class Dance(Dataset):
    """Paper 000's dance set in the project's COCO-keypoint video format (see the module doc)."""

    name = "dance"
    tasks = ("keypoints2d", "tracking")
    description = "dance videos (paper 000's self-built set format): COCO-17 2D poses, track ids, tempo, moves"

    def __init__(self, root: str | os.PathLike[str] | None = None, *, hash_media: bool = True):
        super().__init__(root)
        self.hash_media = hash_media

    def _load(self) -> list[Episode]:
        folder = self.root / "annotations"
        files = sorted(folder.glob("*.json")) if folder.is_dir() else []
        if not files:
            raise DatasetError("expected annotations/*.json in the dance format (datasets/dance/README.md)",
                               path=folder)
        episodes: list[Episode] = []
        for path in files:
            episodes += self._file(self._read(path))
        ids = [e.id for e in episodes]
        dup = next((i for i in ids if ids.count(i) > 1), None)
        if dup is not None:
            raise DatasetError(f"video id {dup!r} appears in more than one annotation file", path=folder)
        return episodes

    def _file(self, path: Path) -> list[Episode]:
        data = read_json(path)
        if not isinstance(data, dict):
            raise DatasetError(f"expected a COCO-keypoint object with videos, images and annotations, found a "
                               f"JSON {type(data).__name__}", path=path)
        check_names(data, COCO17.joints, path)
        gt = parse_coco_keypoints_gt(data, path)
        if gt.num_joints != 17:
            raise DatasetError(f"expected 17 COCO keypoints per person, found {gt.num_joints}", path=path)
        check_visibility(gt.keypoints, (0, 1, 2), path, gt.ann_id)
        raw_videos = data.get("videos")
        if not isinstance(raw_videos, list) or not raw_videos:
            raise DatasetError("expected a top-level 'videos' list with tempo, moves, fps, subject per video",
                               path=path)
        videos = {}
        for i, v in enumerate(raw_videos):
            rec = _video(i, v, path)
            if rec["id"] in videos:
                raise DatasetError(f"videos[{i}]: duplicate video id {rec['id']!r}", path=path)
            videos[rec["id"]] = rec
        images = parse_images(data, path, extra=("video_id", "frame_id"))
        frames_of: dict[str, dict[int, dict[str, Any]]] = {vid: {} for vid in videos}
        for i, im in enumerate(images):
            vid, fid = im["video_id"], im["frame_id"]
            if vid not in videos:
                raise DatasetError(f"images[{i}] (id {im['id']}): video_id {vid!r} is not in 'videos'", path=path)
            if not isinstance(fid, int) or isinstance(fid, bool) or not 0 <= fid < videos[vid]["nframes"]:
                raise DatasetError(f"images[{i}] (id {im['id']}): frame_id expected an integer in 0.."
                                   f"{videos[vid]['nframes'] - 1}, found {fid!r}", path=path)
            if fid in frames_of[vid]:
                raise DatasetError(f"images[{i}] (id {im['id']}): frame {fid} of video {vid!r} is listed twice",
                                   path=path)
            frames_of[vid][fid] = im

        # track_id is ours, not COCO's: read it beside the parsed arrays (gt keeps file order of category 1).
        anns = [a for a in data["annotations"] if a.get("category_id") == gt.category_id]
        per_image: dict[int, list[dict[str, Any]]] = {}
        for n, a in enumerate(anns):
            what = f"annotation {n} (id {a.get('id')})"
            if "track_id" not in a:
                raise DatasetError(f"{what}: missing key 'track_id'", path=path)
            tr = a["track_id"]
            if not isinstance(tr, int) or isinstance(tr, bool) or tr < 0:
                raise DatasetError(f"{what}: track_id expected an integer >= 0, found {tr!r}", path=path)
            iid = int(gt.image_id[n])
            persons = per_image.setdefault(iid, [])
            if any(p["track_id"] == tr for p in persons):
                raise DatasetError(f"{what}: track_id {tr} appears twice in image {iid}", path=path)
            persons.append({"track_id": tr, "keypoints": gt.keypoints[n], "bbox": gt.bbox[n], "id": int(gt.ann_id[n]),
                            "area": float(gt.area[n])})

        episodes = []
        for vid, v in videos.items():
            got = frames_of[vid]
            if len(got) != v["nframes"]:
                missing = next(t for t in range(v["nframes"]) if t not in got)
                raise DatasetError(f"video {vid!r}: expected an image entry for each of its {v['nframes']} frames, "
                                   f"frame {missing} has none", path=path)
            ims = [got[t] for t in range(v["nframes"])]
            size = (v["height"], v["width"]) if v["height"] and v["width"] else None
            frames = self._frames(v, ims, size, path)
            persons = [per_image.get(int(im["id"]), []) for im in ims]
            arrays = stack_persons(persons, 17)
            area = np.full(arrays["track_ids"].shape, np.nan)
            for t, ps in enumerate(persons):
                area[t, :len(ps)] = [p["area"] for p in ps]
            frame_moves = np.full(v["nframes"], "", dtype=object)
            for move, s, e in v["moves"]:
                frame_moves[s:e + 1] = move
            move_names = list(dict.fromkeys(m[0] for m in v["moves"]))
            episodes.append(Episode(
                id=vid, dataset=self.name, subject=v["subject"], fps=v["fps"], skeleton=COCO17,
                labels={"tempo": v["tempo"], "moves": ",".join(move_names), "category": "dance"},
                joints2d=arrays["joints2d"],                                  # (T, P, 17, 3) px, v in {0, 1, 2}
                boxes=arrays["boxes"],                                        # (T, P, 4) xywh px
                track_ids=arrays["track_ids"],                                # (T, P), -1 empty
                frames=frames,
                meta={"moves": v["moves"], "frame_moves": frame_moves, "ann_ids": arrays["ann_ids"], "area": area,
                      "image_ids": np.array([im["id"] for im in ims], dtype=np.int64),
                      "media": "video" if v["file_name"] else "images", "annotation_file": path.name},
            ))
        return episodes

    def _frames(self, v: Mapping[str, Any], ims: list[dict[str, Any]], size: tuple[int, int] | None,
                path: Path) -> ImageFrames | VideoFrames:
        if v["file_name"]:
            video = self.root / v["file_name"]
            if not video.is_file():
                raise DatasetError(f"video file of video {v['id']!r} named in {path.name} not found", path=video)
            if self.hash_media:
                self._read(video)
            return VideoFrames(video, range(v["nframes"]), size)
        files = [self.root / im["file_name"] for im in ims]
        for im, f in zip(ims, files):
            if not f.is_file():
                raise DatasetError(f"image file of image id {im['id']} (video {v['id']!r}, frame {im['frame_id']}) "
                                   f"named in {path.name} not found", path=f)
            if self.hash_media:
                self._read(f)
        return ImageFrames(files, [size] * len(files))

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        return {
            "test": single_split("test", "every video is a test video (no training)", lambda eps: ([], list(eps))),
            # Paper 000 does not state its split; 80/20 by video, stratified by tempo so both tempos are tested.
            "random-80-20": random_fraction_split(
                "random-80-20", "seeded random 80/20 split by video, stratified by tempo (paper 000 states no "
                                "split)", 0.2, seed=0, stratify="tempo"),
        }


def _moves_of(ep: Episode) -> list[dict[str, Any]]:
    raw = ep.meta.get("moves", ())
    out = []
    for m in raw:                                                            # type: ignore[union-attr]
        if isinstance(m, Mapping):
            move, s, e = m.get("move"), m.get("start_frame"), m.get("end_frame")
        else:
            move, s, e = m
        if move not in MOVES or not 0 <= int(s) <= int(e) < (ep.num_frames or 0):
            raise ConfigError(f"episode {ep.id!r}: move {(move, s, e)!r} expected a name in {', '.join(MOVES)} and "
                              f"frames 0 <= start <= end < {ep.num_frames}")
        out.append({"move": str(move), "start_frame": int(s), "end_frame": int(e)})
    return out


def write(episodes: Sequence[Episode], root: Path, *, media: Literal["images", "video"] = "images",
          ann_file: str = "annotations/dance.json", jpeg_quality: int = 95) -> None:
    """Write COCO-17 video episodes in the dance format under ``root``, so that ``Dance(root)`` reads them back.

    Reads from each episode: ``joints2d (T, P, 17, 3)`` pixels, ``track_ids (T, P)`` (default: the slot index
    for every slot with a finite keypoint), ``boxes (T, P, 4)`` (default: the labelled keypoints' extent),
    ``labels["tempo"]``, ``meta["moves"]`` (``(move, start, end)`` tuples or ``{move, start_frame, end_frame}``
    mappings, inclusive frames), ``fps``, ``subject``, and ``frames`` (a callable returning ``(T, H, W, 3)``
    uint8 BGR or an iterator of ``(H, W, 3)``). ``media="images"`` writes ``images/<id>/<t:06d>.jpg`` (JPEG,
    ``jpeg_quality``); ``"video"`` writes ``videos/<id>.mp4`` (mp4v, lossy). Keypoints and boxes are stored as
    JSON numbers, exactly.
    """
    if media not in ("images", "video"):
        raise ConfigError(f"media must be 'images' or 'video', got {media!r}")
    root = Path(root)
    videos, images, anns = [], [], []
    next_image, next_ann = 1, 1
    for ep in episodes:
        if ep.joints2d is None or ep.joints2d.ndim != 4 or ep.joints2d.shape[2:] != (17, 3):
            shape = None if ep.joints2d is None else ep.joints2d.shape
            raise ConfigError(f"episode {ep.id!r}: the dance format needs joints2d of shape (T, P, 17, 3), got "
                              f"{shape}")
        if ep.frames is None:
            raise ConfigError(f"episode {ep.id!r} has no frames; the dance format stores every frame")
        tempo = ep.labels.get("tempo")
        if tempo not in TEMPOS:
            raise ConfigError(f"episode {ep.id!r}: labels['tempo'] expected one of {', '.join(TEMPOS)}, got {tempo!r}")
        if not ep.fps > 0:
            raise ConfigError(f"episode {ep.id!r}: fps expected a positive number, got {ep.fps}")
        t_n, p_n = ep.joints2d.shape[:2]
        j = np.asarray(ep.joints2d, dtype=np.float64)
        present = np.isfinite(j[..., :2]).any(-1).any(-1)                   # (T, P)
        tracks = np.asarray(ep.track_ids) if ep.track_ids is not None else np.where(present, np.arange(p_n), -1)
        frames = iter_frames(ep.frames, f"episode {ep.id!r}")
        video: dict[str, Any] = {"id": ep.id, "nframes": int(t_n), "fps": float(ep.fps), "tempo": tempo,
                                 "subject": ep.subject, "moves": _moves_of(ep)}
        if media == "video":
            video["file_name"] = f"videos/{ep.id}.mp4"
            n, size = write_video(root / video["file_name"], frames, ep.fps)
        else:
            n, size = 0, (0, 0)
            for t, img in enumerate(frames):
                write_image(root / "images" / ep.id / f"{t:06d}.jpg", img, jpeg_quality)
                n, size = n + 1, img.shape[:2]
        if n != t_n:
            raise ConfigError(f"episode {ep.id!r}: frames yielded {n} images for the {t_n} frames of joints2d")
        video["height"], video["width"] = int(size[0]), int(size[1])
        videos.append(video)
        for t in range(t_n):
            iid = next_image
            next_image += 1
            images.append({"id": iid, "video_id": ep.id, "frame_id": t, "width": video["width"],
                           "height": video["height"],
                           "file_name": video.get("file_name", f"images/{ep.id}/{t:06d}.jpg")})
            for p in range(p_n):
                if tracks[t, p] < 0:
                    continue
                kp = np.nan_to_num(j[t, p], nan=0.0)
                if ep.boxes is not None and np.isfinite(ep.boxes[t, p]).all():
                    box = np.asarray(ep.boxes[t, p], dtype=np.float64)
                else:
                    lab = kp[:, 2] > 0
                    lo, hi = (kp[lab, :2].min(0), kp[lab, :2].max(0)) if lab.any() else (np.zeros(2), np.zeros(2))
                    box = np.r_[lo, hi - lo]
                anns.append({"id": next_ann, "image_id": iid, "category_id": 1, "track_id": int(tracks[t, p]),
                             "keypoints": kp.reshape(-1).tolist(), "num_keypoints": int((kp[:, 2] > 0).sum()),
                             "bbox": box.tolist(), "area": float(box[2] * box[3]), "iscrowd": 0})
                next_ann += 1
    data = {"info": {"description": "hri-bench dance format (datasets/dance/README.md)", "version": 1},
            "categories": [{"supercategory": "person", "id": 1, "name": "person", "keypoints": list(COCO17.joints),
                            "skeleton": [[a + 1, b + 1] for a, b in COCO17.edges]}],
            "videos": videos, "images": images, "annotations": anns}
    out = root / ann_file
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=1))
