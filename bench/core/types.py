"""Typed values passed between the stages of a run. Every array field states its shape and unit.

Conventions after loading (adapters convert once): positions in metres, time in seconds, angles in degrees,
pixels for image coordinates. ``T`` frames, ``J`` joints of the episode's skeleton, ``P`` persons.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Literal, Mapping

import numpy as np

if TYPE_CHECKING:  # annotation only: core does not import the layers above it
    from bench.geometry.camera import Camera

__all__ = [
    "CellKey",
    "Direction",
    "Episode",
    "LatencyStats",
    "MetricSpec",
    "MetricValue",
    "PretrainKey",
    "Prediction",
    "UnitScores",
    "RunRecord",
    "Skeleton",
    "Stream",
    "Task",
]

Direction = Literal["lower", "higher"]


@dataclass(frozen=True, slots=True)
class Skeleton:
    """A joint layout kept as data (names, edges, flip pairs, OKS sigmas) with maps to other layouts."""

    name: str
    joints: tuple[str, ...]                         # (J,) joint names in storage order
    edges: tuple[tuple[int, int], ...] = ()         # 0-based index pairs drawn as bones
    flip_pairs: tuple[tuple[int, int], ...] = ()    # left/right index pairs swapped by a horizontal flip
    sigmas: tuple[float, ...] | None = None         # (J,) OKS sigmas where the layout defines them
    maps: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    # maps[other][k] = index in *this* layout of joint k of layout `other`, or -1 where it has no counterpart
    root: tuple[int, ...] = ()                      # joints whose mean is the root (pelvis) for root-relative poses

    def __post_init__(self) -> None:
        n = len(self.joints)
        if len(set(self.joints)) != n:
            raise ValueError(f"skeleton {self.name!r}: joint names must be unique")
        for a, b in (*self.edges, *self.flip_pairs):
            if not (0 <= a < n and 0 <= b < n):
                raise ValueError(f"skeleton {self.name!r}: index pair ({a}, {b}) outside 0..{n - 1}")
        if any(not 0 <= r < n for r in self.root):
            raise ValueError(f"skeleton {self.name!r}: root index outside 0..{n - 1}")
        if self.sigmas is not None and len(self.sigmas) != n:
            raise ValueError(f"skeleton {self.name!r}: expected {n} sigmas, got {len(self.sigmas)}")

    @property
    def num_joints(self) -> int:
        return len(self.joints)

    def index(self, joint: str) -> int:
        try:
            return self.joints.index(joint)
        except ValueError:
            raise KeyError(f"skeleton {self.name!r} has no joint {joint!r} (joints: {', '.join(self.joints)})") from None


@dataclass(frozen=True, slots=True, eq=False)
class Stream:
    """One sensor's measurements of (a subset of) the episode's joints.

    A measurement taken at ``timestamps[k]`` reaches a consumer ``delay`` seconds later; a causal method may
    use it only from ``timestamps[k] + delay`` on.
    """

    name: str                          # e.g. "upper" (VR headset), "full" (smartphone tracker)
    joints: np.ndarray                 # (T, Js, 3) metres, same frame as Episode.joints3d; NaN where dropped
    timestamps: np.ndarray             # (T,) seconds, when each measurement was taken
    joint_index: tuple[int, ...]       # (Js,) indices into the episode skeleton of the measured joints
    delay: float = 0.0                 # seconds from measurement to availability
    noise_std: float | None = None     # metres per axis, where the sensor model states it


@dataclass(frozen=True, slots=True, eq=False)
class Episode:
    """The unit of data: one recording, clip, image or sequence, in SI units.

    Optional arrays are ``None`` when the dataset does not provide them.
    """

    id: str                                          # unique within its dataset
    dataset: str                                     # registry name of the adapter that produced it
    subject: str                                     # performer id ("" where unknown)
    fps: float                                       # frames per second of every per-frame array
    skeleton: Skeleton
    labels: Mapping[str, str] = field(default_factory=dict)  # e.g. {"action": ..., "category": "dance"}
    joints3d: np.ndarray | None = None               # (T, J, 3) metres, world frame of the dataset (see its card)
    joints2d: np.ndarray | None = None               # (T, P, J, 3) x, y pixels and visibility in {0, 1, 2}
    confidence: np.ndarray | None = None             # (T, J) in [0, 1]
    boxes: np.ndarray | None = None                  # (T, P, 4) x, y, w, h pixels
    track_ids: np.ndarray | None = None              # (T, P) int, -1 where no person
    angles: np.ndarray | None = None                 # (T, A) degrees
    streams: tuple[Stream, ...] = ()                 # sensor streams (fusion task)
    frames: Callable[[], object] | None = None       # lazy reader of images / video (OpenCV), not loaded eagerly
    synthetic: bool = False                          # True when the data came from bench.sim
    meta: Mapping[str, object] = field(default_factory=dict)  # adapter-specific facts (camera setting, ...)
    camera: Camera | None = None                     # pinhole camera, world -> image, where the adapter knows it
    joints3d_true: np.ndarray | None = None          # (T, J, 3) metres, clean truth of a noisy joints3d (simulated
                                                     # sets); never read by a method (the joint-angles task drops it)
    head_boxes: np.ndarray | None = None             # (T, P, 4) x, y, w, h pixels, head boxes for PCKh (NaN: none)
    labelled: np.ndarray | None = None               # (T,) bool, frames with annotations (None: every frame)
    source_id: str = ""                              # id of the episode a task derived this one from ("": loaded)
    condition: Mapping[str, str] = field(default_factory=dict)  # the task's condition of a derived episode,
                                                     # e.g. {"delay": "100ms"} or {"perturbation": "blur"}

    @property
    def num_frames(self) -> int:
        for arr in (self.joints3d, self.joints2d, self.confidence, self.angles):
            if arr is not None:
                return int(arr.shape[0])
        return 0

    def stream(self, name: str) -> Stream:
        for s in self.streams:
            if s.name == name:
                return s
        raise KeyError(f"episode {self.id!r} has no stream {name!r} (streams: {[s.name for s in self.streams]})")


@dataclass(frozen=True, slots=True, eq=False)
class Prediction:
    """A method's output for one episode, in the same layout as the task's targets."""

    episode_id: str
    joints3d: np.ndarray | None = None     # (T, J, 3) metres (fusion)
    joints2d: np.ndarray | None = None     # (T, P, J, 3) x, y pixels, score (keypoints2d, tracking)
    scores: np.ndarray | None = None       # (T, P) person scores
    track_ids: np.ndarray | None = None    # (T, P) int
    angles: np.ndarray | None = None       # (T, A) degrees (joint-angles)
    angle_confidence: np.ndarray | None = None  # (T, A) in [0, 1], per-angle confidence (joint-angles)
    label: str | None = None               # predicted class (action)
    class_scores: np.ndarray | None = None  # (C,) class scores (action)

    def arrays(self) -> dict[str, np.ndarray]:
        """The non-empty array fields, for storing."""
        out: dict[str, np.ndarray] = {}
        for name in ("joints3d", "joints2d", "scores", "track_ids", "angles", "angle_confidence", "class_scores"):
            value = getattr(self, name)
            if value is not None:
                out[name] = np.asarray(value)
        return out


@dataclass(frozen=True, slots=True)
class MetricSpec:
    """A metric's identity: how it is named, which way is better, its unit and what exactly it computes."""

    name: str
    direction: Direction
    unit: str
    description: str = ""


@dataclass(frozen=True, slots=True)
class UnitScores:
    """One metric unit by unit, kept so that records scored on the same units can be compared pair by pair.

    ``ids`` name the independent units the CI resampled (episodes, subjects, videos, images), in the order the
    resamples index them; ``values[u]`` is the metric computed on unit ``u`` alone (None where undefined there);
    ``draws[b]`` is the metric on bootstrap resample ``b``, drawn as ``default_rng(resample_seed).integers(0, U,
    (len(draws), U))``. Every record of a task is scored with the same ``resample_seed``, so two records over the
    same ``ids`` share their resamples: ``draws_a - draws_b`` is the paired bootstrap of their difference
    (bench.report.ranking).
    """

    ids: tuple[str, ...]
    values: tuple[float | None, ...]
    draws: tuple[float | None, ...]
    resample_seed: int = 0

    def __post_init__(self) -> None:
        if len(self.values) != len(self.ids):
            raise ValueError(f"per-unit scores: {len(self.ids)} ids but {len(self.values)} values")

    @classmethod
    def from_dict(cls, raw: dict) -> "UnitScores":
        return cls(ids=tuple(raw["ids"]), values=tuple(raw["values"]), draws=tuple(raw["draws"]),
                   resample_seed=int(raw.get("resample_seed", 0)))


@dataclass(frozen=True, slots=True)
class MetricValue:
    """One scored number with its seeded bootstrap 95% CI over ``n`` units of ``unit_of_analysis``."""

    name: str
    value: float
    direction: Direction
    unit: str
    n: int                        # number of resampling units (sequences, segments, images, subjects)
    ci_low: float | None = None
    ci_high: float | None = None
    unit_of_analysis: str = ""    # what the bootstrap resampled, e.g. "episode"
    protocol: str = ""            # exactly what was computed (root-relative or not, joints, ...)
    per_unit: UnitScores | None = None   # the ranked metrics: unit by unit, for paired tests across records


@dataclass(frozen=True, slots=True)
class LatencyStats:
    """Wall-clock time of one real-time step (batch 1) under a fixed protocol."""

    p50_ms: float
    p95_ms: float
    mean_ms: float
    fps: float                    # 1000 / mean_ms
    warmup: int
    iterations: int
    threads: int
    what: str                     # which call was timed


@dataclass(frozen=True, slots=True)
class Task:
    """What a task reads, what it scores and how it splits. The scoring itself lives in bench.tasks."""

    name: str
    description: str
    inputs: tuple[str, ...]       # Episode fields a method may read
    targets: tuple[str, ...]      # Episode fields scored against
    prediction: tuple[str, ...]   # Prediction fields a method must fill
    metrics: tuple[MetricSpec, ...]
    primary: str                  # name of the metric tables rank by
    default_split: str            # split protocol used when --split is not given
    runnable: bool = True         # False while its scorer is not implemented


@dataclass(frozen=True, slots=True)
class PretrainKey:
    """The pre-training set of a cell run with ``--pretrain-on``: what the models learnt from first."""

    dataset: str
    dataset_revision: str
    split: str                    # "all episodes" when the whole set was used
    synthetic: bool

    @property
    def spec(self) -> str:
        """The ``--pretrain-on`` argument that names it: ``DATASET`` or ``DATASET:SPLIT``."""
        return self.dataset + ("" if self.split == "all episodes" else f":{self.split}")


_KEY_TEXT = ("task", "dataset", "dataset_revision", "split", "method", "method_version", "config_hash",
             "protocol_hash", "inputs_hash")


@dataclass(frozen=True, slots=True)
class CellKey:
    """What identifies a cell's result: a record is reused only when its key equals the planned one.

    Stored in the record as :meth:`as_dict` (``preset``, ``pretrain``, ``checkpoint`` and ``stream`` only when set)
    and read back with :meth:`from_dict`, so nothing downstream parses a mapping back into arguments.
    """

    task: str
    dataset: str
    dataset_revision: str                     # the dataset files' revision (bench.datasets.base.file_revision)
    split: str
    method: str
    method_version: str
    config_hash: str                          # the method's name, version and resolved config
    seed: int
    protocol_hash: str                        # what the task scores and how
    inputs_hash: str                          # what the task gives the method
    limit: int | None = None                  # first K test episodes of each fold (--limit)
    preset: str | None = None                 # a named config preset (--preset)
    pretrain: PretrainKey | None = None       # --pretrain-on
    checkpoint: str | None = None             # --preset zoo: sha256 of the zoo checkpoint the cell loads
    stream: str | None = None                 # --stream MODEL: the latency model of a streaming cell

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {f: getattr(self, f) for f in (*_KEY_TEXT, "seed", "limit")}
        if self.preset:
            out["preset"] = self.preset
        if self.pretrain is not None:
            p = self.pretrain
            out["pretrain"] = {"dataset": p.dataset, "dataset_revision": p.dataset_revision, "split": p.split,
                               "synthetic": p.synthetic}
        if self.checkpoint:
            out["checkpoint"] = self.checkpoint
        if self.stream:
            out["stream"] = self.stream
        return out

    @classmethod
    def from_dict(cls, raw: Mapping[str, object]) -> CellKey:
        """The key stored as ``raw``; a ValueError names the first field that is missing, extra or mistyped."""
        def need(ok: bool, field: str, expected: str) -> None:
            if not ok:
                raise ValueError(f"key.{field}: expected {expected}, found {raw.get(field)!r:.60}")

        extra = sorted(set(raw) - {*_KEY_TEXT, "seed", "limit", "preset", "pretrain", "checkpoint", "stream"})
        if extra:
            raise ValueError(f"key: unexpected field {extra[0]!r}")
        for f in _KEY_TEXT:
            need(isinstance(raw.get(f), str), f, "a string")
        for f in ("seed", "limit"):
            v = raw.get(f)
            need((f == "limit" and v is None) or (isinstance(v, int) and not isinstance(v, bool)), f, "an integer")
        need(raw.get("preset") is None or isinstance(raw["preset"], str), "preset", "a string")
        need(raw.get("checkpoint") is None or isinstance(raw["checkpoint"], str), "checkpoint", "a string")
        need(raw.get("stream") is None or isinstance(raw["stream"], str), "stream", "a string")
        pre = raw.get("pretrain")
        pretrain = None
        if pre is not None:
            need(isinstance(pre, Mapping) and set(pre) == {"dataset", "dataset_revision", "split", "synthetic"}
                 and all(isinstance(pre[f], str) for f in ("dataset", "dataset_revision", "split"))
                 and isinstance(pre["synthetic"], bool), "pretrain",
                 "an object with dataset, dataset_revision, split (strings) and synthetic (true/false)")
            pretrain = PretrainKey(str(pre["dataset"]), str(pre["dataset_revision"]), str(pre["split"]),
                                   bool(pre["synthetic"]))
        return cls(**{f: raw[f] for f in _KEY_TEXT}, seed=int(raw["seed"]),  # type: ignore[arg-type]
                   limit=raw.get("limit"), preset=raw.get("preset") or None, pretrain=pretrain,  # type: ignore[arg-type]
                   checkpoint=raw.get("checkpoint") or None,  # type: ignore[arg-type]
                   stream=raw.get("stream") or None)  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True)
class RunRecord:
    """Everything one cell produced: key, metrics, latency, complexity and provenance. Stored as JSON."""

    schema_version: int
    key: CellKey
    metrics: tuple[MetricValue, ...]
    latency: LatencyStats | None
    complexity: Mapping[str, float]           # params, flops (FLOPs = 2 x MACs) where they apply
    provenance: Mapping[str, object]          # git sha/dirty, versions, python, cpu, threads, date, wall time
    predictions: Mapping[str, str]            # {"path": relative path in the store, "sha256": ...}
    config: Mapping[str, object]              # the method's resolved config
    synthetic: bool                           # whether the dataset was synthetic
    n_episodes: int
    extras: Mapping[str, object] = field(default_factory=dict)  # task-specific tables: confusion matrix,
                                              # per-subject accuracy, curves (JSON-serialisable)

    def metric(self, name: str) -> MetricValue:
        for m in self.metrics:
            if m.name == name:
                return m
        raise KeyError(f"record has no metric {name!r} (metrics: {[m.name for m in self.metrics]})")
