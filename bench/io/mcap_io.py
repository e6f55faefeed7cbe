"""MCAP recordings of episodes and predictions as ROS 2 messages, readable in Foxglove and by ``mcap`` adapters.

Write: ``write_episodes_mcap(path, episodes, predictions, method="ekf@1")``. Read: ``read_mcap(path)`` (episodes,
predictions, method) or ``read_skeleton_mcap(path)`` (episodes only). No ROS installation is needed: messages are
encoded from their definition text by ``mcap-ros2-support`` (CDR, ``ros2msg`` schemas, profile ``ros2``).

Topics, per episode (``<ep>`` is the episode id reduced to a ROS name: ``[A-Za-z0-9_]``, not starting with a
digit, de-duplicated with ``_2``, ``_3``; the true id is in the metadata)::

    /<ep>/ground_truth/joints3d         hri_bench_msgs/msg/Skeleton  one person, metres, confidence if any
    /<ep>/ground_truth/joints2d         hri_bench_msgs/msg/Skeleton  P persons, pixels (z = 0), visibility
    /<ep>/stream/<name>/joints3d        hri_bench_msgs/msg/Skeleton  a sensor stream's joint subset
    /<ep>/prediction/joints3d           hri_bench_msgs/msg/Skeleton  the method's output, metres
    /<ep>/prediction/joints2d           hri_bench_msgs/msg/Skeleton  pixels, score in ``confidence``
    /<ep>/camera/image                  sensor_msgs/msg/Image        when the episode has frames
    /<ep>/ground_truth/scene            foxglove.SceneUpdate         3D: joint spheres and bones (JSON), for
    /<ep>/prediction/scene              foxglove.SceneUpdate         Foxglove's 3D panel (truth green, ours orange)
    /<ep>/ground_truth/annotations      foxglove.ImageAnnotations    2D: joint points and bones (JSON), drawn
    /<ep>/prediction/annotations        foxglove.ImageAnnotations    over the image by Foxglove's Image panel

Times: frame ``k`` is stamped (``header.stamp``) and logged at ``start_time_ns + k / fps``; still images (fps 0)
are one second apart in their order across the recording (:data:`STILL_STEP_NS`). A stream's message
is stamped when measured (``timestamps[k]``) and logged when it becomes available (``timestamps[k] + delay``), so
a replay shows the delay. NaN (a missing joint or person) is stored as NaN (``float64`` points); the
confidence is ``float32``. Metadata records ``hri_bench.episode`` (one per episode: id, topic prefix, dataset,
subject, fps, skeleton, labels, frame count, streams) and ``hri_bench.run`` (method) make the read exact;
without them (a recording from elsewhere) episodes are found from the topic names, the fps from the median
stamp step and the skeleton from the message's ``layout`` and ``joint_names``.

Kept as one module: the writer and the reader of one set of topics, schemas and metadata keys, which must change
together.
"""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from bench.core.errors import ConfigError, DatasetError
from bench.core.files import atomic_open
from bench.geometry.skeletons import LAYOUTS
from bench.core.types import Episode, Prediction, Skeleton, Stream

__all__ = ["SKELETON_TYPE", "SKELETON_MSGDEF", "IMAGE_TYPE", "IMAGE_MSGDEF", "SCENE_UPDATE_TYPE",
           "IMAGE_ANNOTATIONS_TYPE", "STILL_STEP_NS", "McapRecording", "write_episodes_mcap", "read_mcap",
           "read_skeleton_mcap", "topic_prefixes"]

SKELETON_TYPE = "hri_bench_msgs/msg/Skeleton"
IMAGE_TYPE = "sensor_msgs/msg/Image"

# ros2msg schema text: the message, then each dependency after a line of 80 '=' and "MSG: <type>", the layout
# rosbag2 and Foxglove write and read. Dependencies use the short "pkg/Type" form, as rosbag2 does.
_SEP = "=" * 80
_HEADER_DEPS = f"""{_SEP}
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
{_SEP}
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
SKELETON_MSGDEF = f"""# One instant of P persons' joints of one layout, person-major: positions[p * J + j].
std_msgs/Header header
string layout                      # bench.geometry.skeletons layout name, e.g. coco17, unity18
string[] joint_names               # (J,)
int32[] track_ids                  # (P,) person ids, -1 where none; empty for a single untracked person
geometry_msgs/Point[] positions    # (P*J,) metres (3D) or pixels with z = 0 (2D); NaN where missing
float32[] confidence               # (P*J,) confidence / visibility / score; empty when there is none
{_HEADER_DEPS}{_SEP}
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
"""
IMAGE_MSGDEF = f"""std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
{_HEADER_DEPS}"""

# numpy (dtype, channels) <-> sensor_msgs/Image encodings; 3-channel uint8 is BGR, OpenCV's order.
_ENCODINGS = {("uint8", 1): "mono8", ("uint8", 3): "bgr8", ("uint8", 4): "bgra8", ("uint16", 1): "mono16",
              ("float32", 1): "32FC1"}
_DECODINGS = {v: k for k, v in _ENCODINGS.items()} | {"rgb8": ("uint8", 3), "rgba8": ("uint8", 4)}
_TOPIC = re.compile(r"^/(?P<ep>[A-Za-z_][A-Za-z0-9_]*)/(?P<kind>ground_truth|prediction|stream/(?P<stream>[A-Za-z0-9_]+))"
                    r"/(?P<field>joints3d|joints2d)$")


def _require_mcap():
    try:
        import mcap.reader  # noqa: F401
        import mcap_ros2.writer  # noqa: F401
    except ImportError:
        raise ConfigError("MCAP support needs the mcap extra: pip install 'hri-bench[mcap]'") from None


def topic_prefixes(ids: Iterable[str]) -> dict[str, str]:
    """Episode id → a unique ROS-name token (``[A-Za-z0-9_]``, not starting with a digit)."""
    out: dict[str, str] = {}
    used: set[str] = set()
    for eid in ids:
        base = re.sub(r"[^A-Za-z0-9_]", "_", eid) or "episode"
        if not (base[0].isalpha() or base[0] == "_"):
            base = "e" + base
        token, n = base, 1
        while token in used:
            n += 1
            token = f"{base}_{n}"
        used.add(token)
        out[eid] = token
    return out


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


STILL_STEP_NS = 1_000_000_000   # still images (fps 0) are stamped one second apart, in their order


def _step_ns(fps: float) -> float:
    """Nanoseconds from one frame to the next: ``1e9 / fps``, or :data:`STILL_STEP_NS` for still images."""
    return 1e9 / fps if fps > 0 else float(STILL_STEP_NS)


def _frame_ns(k: int, fps: float, start_ns: int) -> int:
    return start_ns + int(round(k * _step_ns(fps)))


def _frame_index(stamp: int, fps: float, start_ns: int) -> int:
    return int(round((stamp - start_ns) / _step_ns(fps)))


def _skeleton_msg(ns: int, frame_id: str, layout: str, names: Sequence[str], points: np.ndarray,
                  conf: np.ndarray | None, track_ids: np.ndarray | None) -> dict[str, Any]:
    """``points (P*J, 3)``, ``conf (P*J,)`` → a Skeleton message dict."""
    return {"header": {"stamp": _stamp(ns), "frame_id": frame_id}, "layout": layout, "joint_names": list(names),
            "track_ids": [] if track_ids is None else [int(t) for t in track_ids],
            "positions": [{"x": float(x), "y": float(y), "z": float(z)} for x, y, z in points],
            "confidence": [] if conf is None else [float(c) for c in conf]}


def _image_msg(ns: int, img: np.ndarray) -> dict[str, Any]:
    img = np.ascontiguousarray(img)
    channels = 1 if img.ndim == 2 else int(img.shape[2])
    enc = _ENCODINGS.get((img.dtype.name, channels))
    if enc is None or img.ndim not in (2, 3):
        raise ConfigError(f"cannot store an image of shape {img.shape} and dtype {img.dtype} as sensor_msgs/Image; "
                          f"expected one of {sorted(_ENCODINGS)} (dtype, channels)")
    return {"header": {"stamp": _stamp(ns), "frame_id": "camera"}, "height": int(img.shape[0]),
            "width": int(img.shape[1]), "encoding": enc, "is_bigendian": 0,
            "step": int(img.shape[1] * channels * img.dtype.itemsize), "data": img.tobytes()}


def _images(frames: object) -> Iterable[np.ndarray]:
    """The images of ``Episode.frames()``: an array (T, H, W[, C]) or any iterable of (H, W[, C]) arrays."""
    if isinstance(frames, np.ndarray) and frames.ndim in (3, 4):
        return iter(frames)
    return (np.asarray(f) for f in frames)  # type: ignore[union-attr]


# -- Foxglove: the schemas its 3D and Image panels draw, JSON-encoded beside the raw skeleton messages ---------

SCENE_UPDATE_TYPE = "foxglove.SceneUpdate"
IMAGE_ANNOTATIONS_TYPE = "foxglove.ImageAnnotations"


def _obj(title: str, **properties: dict) -> dict:
    return {"title": title, "type": "object", "properties": properties}


def _arr(items: dict) -> dict:
    return {"type": "array", "items": items}


_NUM, _INT, _STR, _BOOL = {"type": "number"}, {"type": "integer"}, {"type": "string"}, {"type": "boolean"}
_TIME = _obj("time", sec=_INT, nsec=_INT)
_VEC3 = _obj("foxglove.Vector3", x=_NUM, y=_NUM, z=_NUM)
_COLOR = _obj("foxglove.Color", r=_NUM, g=_NUM, b=_NUM, a=_NUM)
_POSE = _obj("foxglove.Pose", position=_VEC3, orientation=_obj("foxglove.Quaternion", x=_NUM, y=_NUM, z=_NUM, w=_NUM))
# The fields of Foxglove's message schemas (github.com/foxglove/schemas) that these recordings fill.
SCENE_UPDATE_SCHEMA = _obj(SCENE_UPDATE_TYPE, deletions=_arr(_obj("foxglove.SceneEntityDeletion", timestamp=_TIME,
                                                                  type=_INT, id=_STR)),
                           entities=_arr(_obj(
                               "foxglove.SceneEntity", timestamp=_TIME, frame_id=_STR, id=_STR,
                               lifetime=_obj("duration", sec=_INT, nsec=_INT), frame_locked=_BOOL,
                               spheres=_arr(_obj("foxglove.SpherePrimitive", pose=_POSE, size=_VEC3, color=_COLOR)),
                               lines=_arr(_obj("foxglove.LinePrimitive", type=_INT, pose=_POSE, thickness=_NUM,
                                               scale_invariant=_BOOL, points=_arr(_obj("foxglove.Point3", x=_NUM,
                                                                                       y=_NUM, z=_NUM)),
                                               color=_COLOR, colors=_arr(_COLOR), indices=_arr(_INT))))))
IMAGE_ANNOTATIONS_SCHEMA = _obj(IMAGE_ANNOTATIONS_TYPE, points=_arr(_obj(
    "foxglove.PointsAnnotation", timestamp=_TIME, type=_INT, points=_arr(_obj("foxglove.Point2", x=_NUM, y=_NUM)),
    outline_color=_COLOR, outline_colors=_arr(_COLOR), fill_color=_COLOR, thickness=_NUM)))

_IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
_COLOURS = {"ground_truth": {"r": 0.2, "g": 0.75, "b": 0.3, "a": 1.0},      # truth green, predictions orange
            "prediction": {"r": 1.0, "g": 0.5, "b": 0.05, "a": 1.0}}
_LINE_LIST, _POINTS, _POINTS_LINE_LIST = 2, 1, 4      # LinePrimitive.type, PointsAnnotation.type values


def _time(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _scene_update(ns: int, entity: str, joints: np.ndarray, edges: Sequence[tuple[int, int]],
                  colour: dict[str, float]) -> dict[str, Any]:
    """One person's 3D skeleton (``joints (J, 3)`` metres) as spheres at the joints and a line list of bones;
    missing (NaN) joints and their bones are left out."""
    ok = np.isfinite(joints).all(axis=1)

    def point(j: int) -> dict[str, float]:
        return {"x": float(joints[j, 0]), "y": float(joints[j, 1]), "z": float(joints[j, 2])}

    spheres = [{"pose": {"position": point(j), "orientation": _IDENTITY["orientation"]},
                "size": {"x": 0.05, "y": 0.05, "z": 0.05}, "color": colour} for j in np.flatnonzero(ok)]
    bones = [point(j) for a, b in edges if ok[a] and ok[b] for j in (a, b)]
    return {"deletions": [], "entities": [{
        "timestamp": _time(ns), "frame_id": "world", "id": entity, "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False, "spheres": spheres,
        "lines": [{"type": _LINE_LIST, "pose": _IDENTITY, "thickness": 0.02, "scale_invariant": False,
                   "points": bones, "color": colour, "colors": [], "indices": []}] if bones else []}]}


def _image_annotations(ns: int, persons: np.ndarray, edges: Sequence[tuple[int, int]],
                       colour: dict[str, float]) -> dict[str, Any]:
    """``persons (P, J, 3)`` x, y pixels and visibility / score as joint points and bone lines per person; joints
    with visibility 0 or no finite position are left out."""
    points = []
    for person in persons:
        ok = np.isfinite(person[:, :2]).all(axis=1) & (np.nan_to_num(person[:, 2]) > 0)
        if not ok.any():
            continue

        def xy(j: int, person=person) -> dict[str, float]:
            return {"x": float(person[j, 0]), "y": float(person[j, 1])}

        common = {"timestamp": _time(ns), "outline_color": colour, "outline_colors": [], "fill_color": colour}
        points.append({**common, "type": _POINTS, "points": [xy(j) for j in np.flatnonzero(ok)], "thickness": 4.0})
        bones = [xy(j) for a, b in edges if ok[a] and ok[b] for j in (a, b)]
        if bones:
            points.append({**common, "type": _POINTS_LINE_LIST, "points": bones, "thickness": 2.0})
    return {"points": points}


class _JsonChannels:
    """Foxglove's JSON-encoded channels in the same file as the ROS 2 ones (MCAP allows mixed encodings)."""

    def __init__(self, writer) -> None:
        self._mcap = writer._writer          # mcap_ros2's Writer wraps an mcap.writer.Writer
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}

    def write(self, topic: str, schema: dict, message: dict, ns: int, sequence: int) -> None:
        name = schema["title"]
        if name not in self._schemas:
            self._schemas[name] = self._mcap.register_schema(name=name, encoding="jsonschema",
                                                             data=json.dumps(schema).encode())
        if topic not in self._channels:
            self._channels[topic] = self._mcap.register_channel(topic=topic, message_encoding="json",
                                                                schema_id=self._schemas[name])
        self._mcap.add_message(channel_id=self._channels[topic], log_time=ns, publish_time=ns, sequence=sequence,
                               data=json.dumps(message, allow_nan=False).encode())


def write_episodes_mcap(path: str | PathLike[str], episodes: Sequence[Episode],
                        predictions: Sequence[Prediction] | None = None, *, method: str | None = None,
                        start_time_ns: int = 0, run: Mapping[str, object] | None = None) -> Path:
    """Write ``episodes`` (and a method's ``predictions``, matched by episode id) to one MCAP file.

    ``method`` names the method (e.g. ``"ekf@1"``) in the ``hri_bench.run`` metadata; ``run`` adds more keys
    there (a run record's key). Returns the path written.
    """
    _require_mcap()
    from mcap_ros2.writer import Writer

    path = Path(path)
    preds = {p.episode_id: p for p in (predictions or ())}
    ids = [e.id for e in episodes]
    if len(set(ids)) != len(ids):
        raise ConfigError("episode ids must be unique within one recording")
    stray = sorted(set(preds) - set(ids))
    if stray:
        raise ConfigError(f"predictions for episodes not being written: {stray[:5]}")
    prefixes = topic_prefixes(ids)
    stills = 0
    with atomic_open(path) as fh, Writer(fh) as w:      # a failed export leaves no partial file
        skel_schema = w.register_msgdef(SKELETON_TYPE, SKELETON_MSGDEF)
        foxglove = _JsonChannels(w)
        img_schema = None
        if method is not None or run:
            w.add_metadata("hri_bench.run", {"method": method or "", **{k: json.dumps(v) for k, v in (run or {}).items()}})
        for ep in episodes:
            p = prefixes[ep.id]
            sk = ep.skeleton
            names = sk.joints
            start_ns = start_time_ns
            if ep.fps <= 0:                  # still images: one after another, a second apart, in their order
                start_ns, stills = start_time_ns + stills * STILL_STEP_NS, stills + ep.num_frames
            w.add_metadata("hri_bench.episode", {
                "id": ep.id, "topic_prefix": p, "dataset": ep.dataset, "subject": ep.subject, "fps": repr(ep.fps),
                "skeleton": sk.name, "joint_names": json.dumps(list(names)), "labels": json.dumps(dict(ep.labels)),
                "num_frames": str(ep.num_frames), "synthetic": json.dumps(ep.synthetic),
                "start_time_ns": str(start_ns),
                "streams": json.dumps([{"name": s.name, "joint_index": list(s.joint_index), "delay": s.delay,
                                        "noise_std": s.noise_std} for s in ep.streams]),
            })

            def put(topic: str, arr3d: np.ndarray | None, arr2d: np.ndarray | None, conf: np.ndarray | None,
                    tids: np.ndarray | None) -> None:
                colour = _COLOURS[topic]
                if arr3d is not None:                                            # (T, J, 3) metres
                    for k in range(arr3d.shape[0]):
                        ns = _frame_ns(k, ep.fps, start_ns)
                        w.write_message(f"/{p}/{topic}/joints3d", skel_schema, _skeleton_msg(
                            ns, "world", sk.name, names, arr3d[k], None if conf is None else conf[k], None),
                            log_time=ns, publish_time=ns, sequence=k)
                        foxglove.write(f"/{p}/{topic}/scene", SCENE_UPDATE_SCHEMA,
                                       _scene_update(ns, f"{p}/{topic}", arr3d[k], sk.edges, colour), ns, k)
                if arr2d is not None:                                            # (T, P, J, 3) px, vis/score
                    t, n_p, n_j = arr2d.shape[:3]
                    for k in range(t):
                        ns = _frame_ns(k, ep.fps, start_ns)
                        pts = np.concatenate([arr2d[k, :, :, :2], np.zeros((n_p, n_j, 1))], axis=-1).reshape(-1, 3)
                        w.write_message(f"/{p}/{topic}/joints2d", skel_schema, _skeleton_msg(
                            ns, "camera", sk.name, names, pts, arr2d[k, :, :, 2].reshape(-1),
                            None if tids is None else tids[k]), log_time=ns, publish_time=ns, sequence=k)
                        foxglove.write(f"/{p}/{topic}/annotations", IMAGE_ANNOTATIONS_SCHEMA,
                                       _image_annotations(ns, arr2d[k], sk.edges, colour), ns, k)

            put("ground_truth", ep.joints3d, ep.joints2d, ep.confidence, ep.track_ids)
            for s in ep.streams:
                sub = [names[i] for i in s.joint_index]
                for k in range(s.joints.shape[0]):
                    stamp = start_ns + int(round(float(s.timestamps[k]) * 1e9))
                    avail = stamp + int(round(s.delay * 1e9))
                    w.write_message(f"/{p}/stream/{re.sub(r'[^A-Za-z0-9_]', '_', s.name)}/joints3d", skel_schema,
                                    _skeleton_msg(stamp, "world", sk.name, sub, s.joints[k], None, None),
                                    log_time=avail, publish_time=stamp, sequence=k)
            if ep.id in preds:
                pr = preds[ep.id]
                put("prediction", pr.joints3d, pr.joints2d, None, pr.track_ids)
            if ep.frames is not None:
                img_schema = img_schema or w.register_msgdef(IMAGE_TYPE, IMAGE_MSGDEF)
                for k, img in enumerate(_images(ep.frames())):
                    ns = _frame_ns(k, ep.fps, start_ns)
                    w.write_message(f"/{p}/camera/image", img_schema, _image_msg(ns, img), log_time=ns,
                                    publish_time=ns, sequence=k)
    return path


# -- reading ------------------------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class McapRecording:
    """What one recording holds: the episodes, the predictions stored beside them and the method's name."""

    episodes: tuple[Episode, ...]
    predictions: tuple[Prediction, ...]
    method: str | None
    run: Mapping[str, object]


@dataclass(slots=True)
class _Topic:
    names: tuple[str, ...] = ()
    layout: str = ""
    stamps: list[int] | None = None          # header stamps, ns
    logs: list[int] | None = None            # log times, ns
    points: list[np.ndarray] | None = None   # each (P*J, 3)
    conf: list[np.ndarray] | None = None     # each (P*J,) or (0,)
    tids: list[np.ndarray] | None = None     # each (P,) or (0,)


def _open_reader(path: Path, fh):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    return make_reader(fh, decoder_factories=[DecoderFactory()])


def _collect(path: Path) -> tuple[dict[str, _Topic], list[tuple[str, dict[str, str]]]]:
    from mcap.exceptions import McapError

    topics: dict[str, _Topic] = {}
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise DatasetError(f"cannot read MCAP file: {exc.strerror}", path=path) from None
    try:
        with fh:
            reader = _open_reader(path, fh)
            metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
            summary = reader.get_summary()
            skeleton_topics = None if summary is None else [   # decode only the skeletons (not images, Foxglove JSON)
                c.topic for c in summary.channels.values()
                if summary.schemas.get(c.schema_id) is not None and summary.schemas[c.schema_id].name == SKELETON_TYPE]
            fh.seek(0)
            reader = _open_reader(path, fh)
            for schema, channel, message, msg in reader.iter_decoded_messages(
                    topics=skeleton_topics, log_time_order=True):
                if schema is None or schema.name != SKELETON_TYPE or not _TOPIC.match(channel.topic):
                    continue  # other topics of a recording (tf, images, ...) are not skeletons
                t = topics.setdefault(channel.topic, _Topic(tuple(msg.joint_names), msg.layout, [], [], [], [], []))
                n_j = len(t.names)
                if tuple(msg.joint_names) != t.names or (n_j and len(msg.positions) % n_j):
                    raise DatasetError(f"topic {channel.topic} at log time {message.log_time} ns: expected "
                                       f"{n_j} joints {list(t.names)[:4]}..., found {len(msg.positions)} points for "
                                       f"joints {list(msg.joint_names)[:4]}...", path=path)
                t.stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
                t.logs.append(message.log_time)
                t.points.append(np.array([(q.x, q.y, q.z) for q in msg.positions], dtype=np.float64).reshape(-1, 3))
                t.conf.append(np.asarray(msg.confidence, dtype=np.float32))
                t.tids.append(np.asarray(msg.track_ids, dtype=np.int64))
    except (McapError, OSError, ValueError, KeyError, EOFError, struct.error) as exc:
        # a truncated file makes the reader seek before the start (OSError) or unpack short records
        raise DatasetError(f"expected a readable MCAP recording of ROS 2 messages ({type(exc).__name__}: {exc})",
                           path=path) from None
    return topics, metadata


def _json(meta: Mapping[str, str], key: str, default: Any, path: Path) -> Any:
    if key not in meta:
        return default
    try:
        return json.loads(meta[key])
    except json.JSONDecodeError:
        raise DatasetError(f"metadata hri_bench.episode key {key!r}: expected JSON, found {meta[key]!r:.60}",
                           path=path) from None


def _skeleton(layout: str, names: tuple[str, ...]) -> Skeleton:
    known = LAYOUTS.get(layout)
    if known is not None and known.joints == names:
        return known
    return Skeleton(name=layout or "custom", joints=names)


def _per_frame(t: _Topic, fps: float, start: int, n: int, path: Path, topic: str) -> tuple[np.ndarray, ...]:
    """Stack a topic's messages into frame-indexed arrays; frames with no message stay NaN."""
    n_j = len(t.names)
    n_p = max((len(p) // max(n_j, 1) for p in t.points), default=1)
    pts = np.full((n, n_p * n_j, 3), np.nan)
    conf = np.full((n, n_p * n_j), np.nan, dtype=np.float32)
    tids = np.full((n, n_p), -1, dtype=np.int64)
    has_conf = False
    for stamp, p, c, ids in zip(t.stamps, t.points, t.conf, t.tids):
        k = _frame_index(stamp, fps, start)
        if not 0 <= k < n:
            raise DatasetError(f"topic {topic}: a message stamped {stamp} ns falls outside frames 0..{n - 1} at "
                               f"{fps} fps", path=path)
        pts[k, : len(p)] = p
        if c.size:
            conf[k, : c.size] = c
            has_conf = True
        tids[k, : ids.size] = ids
    return pts.reshape(n, n_p, n_j, 3), (conf.reshape(n, n_p, n_j) if has_conf else None), tids


def _stream_token(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", name)


def _timing(prefix: str, parts: Mapping[str, _Topic], em: Mapping[str, str], path: Path) -> tuple[float, int, int]:
    """(fps, start ns, frame count) of one episode, from its metadata or else from its messages' stamps."""
    frame_topics = [t for k, t in parts.items() if not k.startswith("stream/")]
    if "fps" in em:
        fps = float(em["fps"])
    else:
        gt = parts.get("ground_truth/joints3d") or parts.get("ground_truth/joints2d") or next(iter(frame_topics), None)
        steps = np.diff(sorted(set(gt.stamps))) if gt is not None else np.zeros(0)
        if steps.size == 0:
            raise DatasetError(f"episode /{prefix}: expected hri_bench.episode metadata or at least two frames to "
                               "infer the fps from", path=path)
        fps = 1e9 / float(np.median(steps))
    start = int(em.get("start_time_ns", min((s for t in frame_topics for s in t.stamps), default=0)))
    if "num_frames" in em:
        return fps, start, int(em["num_frames"])
    return fps, start, max((_frame_index(max(t.stamps), fps, start) + 1 for t in frame_topics), default=0)


def _episode(prefix: str, parts: Mapping[str, _Topic], em: Mapping[str, str],
             path: Path) -> tuple[Episode, Prediction | None]:
    """One episode (and the prediction recorded beside it) from its topics and ``hri_bench.episode`` metadata."""
    fps, start, n = _timing(prefix, parts, em, path)
    first = next(iter(parts.values()), _Topic())
    gt = parts.get("ground_truth/joints3d") or parts.get("ground_truth/joints2d") or first
    skeleton = _skeleton(em.get("skeleton", gt.layout), tuple(_json(em, "joint_names", list(gt.names), path)))
    arrays: dict[str, dict[str, np.ndarray | None]] = {"ground_truth": {}, "prediction": {}}
    streams: list[Stream] = []
    declared = {_stream_token(d["name"]): d for d in _json(em, "streams", [], path)}
    for key, t in parts.items():
        topic = f"/{prefix}/{key}"
        if key.startswith("stream/"):
            d = declared.get(key.split("/")[1], {})
            try:
                index = tuple(d.get("joint_index") or [skeleton.index(j) for j in t.names])
            except KeyError as exc:
                raise DatasetError(f"topic {topic}: {exc.args[0]}", path=path) from None
            delay = float(d["delay"]) if "delay" in d else float(np.median(np.subtract(t.logs, t.stamps))) / 1e9
            streams.append(Stream(d.get("name", key.split("/")[1]), np.stack(t.points),            # (T_s, Js, 3)
                                  (np.asarray(t.stamps, dtype=np.int64) - start) / 1e9,             # (T_s,) s
                                  index, delay, d.get("noise_std")))
            continue
        if t.names != skeleton.joints:
            raise DatasetError(f"topic {topic}: expected the {len(skeleton.joints)} joints of {skeleton.name}, found "
                               f"{len(t.names)} ({', '.join(t.names[:3])}, ...)", path=path)
        kind, fld = key.split("/")
        pts, conf, tids = _per_frame(t, fps, start, n, path, topic)
        if fld == "joints3d":
            arrays[kind]["joints3d"] = pts[:, 0]                                                 # (T, J, 3)
            arrays[kind]["confidence"] = None if conf is None else conf[:, 0].astype(np.float64)  # (T, J)
        else:
            vis = np.zeros(pts.shape[:3]) if conf is None else conf.astype(np.float64)
            arrays[kind]["joints2d"] = np.concatenate([pts[..., :2], vis[..., None]], axis=-1)  # (T, P, J, 3)
            arrays[kind]["track_ids"] = tids if any(i.size for i in t.tids) else None            # (T, P)
    order = list(declared)
    streams.sort(key=lambda s: order.index(_stream_token(s.name)) if _stream_token(s.name) in order else len(order))
    g, pr = arrays["ground_truth"], arrays["prediction"]
    ep = Episode(
        id=em.get("id", prefix), dataset=em.get("dataset", "mcap"), subject=em.get("subject", ""), fps=fps,
        skeleton=skeleton, labels=_json(em, "labels", {}, path), joints3d=g.get("joints3d"),
        joints2d=g.get("joints2d"), confidence=g.get("confidence"), track_ids=g.get("track_ids"),
        streams=tuple(streams), frames=_frames_reader(path, f"/{prefix}/camera/image"),
        synthetic=bool(_json(em, "synthetic", False, path)), meta={"recording": path.name, "topic_prefix": prefix})
    pred = Prediction(episode_id=ep.id, joints3d=pr.get("joints3d"), joints2d=pr.get("joints2d"),
                      track_ids=pr.get("track_ids")) if pr else None
    return ep, pred


def read_mcap(path: str | PathLike[str]) -> McapRecording:
    """Read a recording written by :func:`write_episodes_mcap` (or any with the same topics and messages)."""
    _require_mcap()
    path = Path(path)
    topics, metadata = _collect(path)
    run = next((m for name, m in metadata if name == "hri_bench.run"), {})
    # Episodes in the order the metadata lists them, then any found only from their topics.
    by_prefix: dict[str, tuple[dict[str, _Topic], dict[str, str]]] = {
        m.get("topic_prefix", ""): ({}, m) for name, m in metadata if name == "hri_bench.episode"}
    for topic, t in sorted(topics.items()):
        prefix, rest = topic[1:].split("/", 1)
        by_prefix.setdefault(prefix, ({}, {}))[0][rest] = t
    episodes, predictions = [], []
    for prefix, (parts, em) in by_prefix.items():
        ep, pred = _episode(prefix, parts, em, path)
        episodes.append(ep)
        if pred is not None:
            predictions.append(pred)
    try:
        run_info = {k: json.loads(v) for k, v in run.items() if k != "method"}
    except json.JSONDecodeError:
        raise DatasetError("metadata hri_bench.run: expected JSON values", path=path) from None
    return McapRecording(tuple(episodes), tuple(predictions), run.get("method") or None, run_info)


def _frames_reader(path: Path, topic: str):
    """A lazy reader of a recording's images on ``topic`` as (H, W[, C]) arrays, or None when there are none."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or not any(c.topic == topic for c in summary.channels.values()):
        return None

    def frames() -> list[np.ndarray]:
        out = []
        with open(path, "rb") as fh:
            for _, _, _, msg in _open_reader(path, fh).iter_decoded_messages(topics=[topic], log_time_order=True):
                dtype, ch = _DECODINGS[msg.encoding]
                img = np.frombuffer(bytes(msg.data), dtype=dtype).reshape(msg.height, msg.width, ch)
                out.append(img[..., 0] if ch == 1 else img)
        return out

    return frames


def read_skeleton_mcap(path: str | PathLike[str]) -> list[Episode]:
    """The episodes of a recording (ground truth and sensor streams; predictions are left out)."""
    return list(read_mcap(path).episodes)
