"""The keypoints2d task (paper 000, Tables 1-3): 2D keypoints of every person, top-down from person boxes.

**Protocol: top-down with ground-truth person boxes.** A method reads ``Episode.frames`` and the annotated
person boxes ``Episode.boxes (T, P, 4)`` xywh px, and returns ``Prediction.joints2d (T, P, J, 3)`` (x, y px,
keypoint score) in the dataset's own layout, slot ``p`` being the person in box ``p``, plus person scores
``Prediction.scores (T, P)``. Paper 000 does not say which boxes it used; MMPose's COCO tables use a person
detector (56.4 human AP) while its training logs use ground-truth boxes, which reads 1.5-2 AP higher (mmpose
#154, #993; reference/metrics.md b.1 item 7). Numbers here are therefore GT-box numbers: an upper bound on
what the same model scores behind a detector. A slot without a box (NaN) is a person the method cannot see.

Scoring, per dataset layout (only frames ``Episode.labelled`` marks, where the adapter has that flag):

- **COCO OKS** (layouts with OKS sigmas: coco17, posetrack17): the ten pycocotools numbers through
  :func:`bench.metrics.coco.evaluate_keypoints` (maxDets 20). Every annotated slot is a GT person (COCO's
  ``iscrowd`` / ``num_keypoints`` from ``meta`` where the adapter keeps them, else not crowd and the labelled
  count). The OKS scale is the segment area ``meta["area"]`` where every person has one (COCO, dance); otherwise
  (PoseTrack) ``0.53 x box w x h`` (xtcocotools ``use_area=False``); ``MetricValue.protocol`` says which. A
  predicted person is a detection where any of its keypoints is finite, scored by ``Prediction.scores`` (the
  mean keypoint score where that is missing); non-finite keypoints are misses. AP/AR over persons the
  annotations cannot support (e.g. APm without medium persons, pycocotools' -1) is left out of the metrics.
- **PCKh@0.5** where a head size exists: head boxes (0.6 x diagonal: PoseTrack's, and MPII's official ones from
  ``mpii_gt_val.mat``) or, for MPII without that file, the substitute ``0.75 x ‖head_top − upper_neck‖``
  calibrated to the official head size (:data:`bench.metrics.pck.SEGMENT_TO_HEAD_SIZE`); every row names its
  source. MMPose's strict ``d < 0.5``; MPII's mean masks pelvis and thorax, other layouts average all joints
  (count-weighted). ``bench score mpii`` gives the official file-level numbers (HRNet's ``<=``, both means).
- **PoseTrack's own AP** (``poseval_ap``, layouts with poseval's 15 joints and a head box for every GT person:
  posetrack18): poseval's ``evaluateAP`` through :mod:`bench.metrics.posetrack_eval` on the arrays ``bench score
  posetrack`` builds from files (:mod:`bench.tasks.poseval_frames`: annotated persons with their head boxes and
  the frames' ignore polygons; every slot with a finite predicted keypoint a predicted person, each keypoint a
  detection scored by its keypoint score). Matching is poseval's (PCKh 0.5 inclusive, ``assignGTmulti``), not
  the box slots. The value is the mean AP over
  the 15 joints (poseval's "Total"); per-joint AP, precision, recall and the printed group columns are in the
  record's extras. Its CI resamples videos (the OKS resamples).
- **Keypoint accuracy / recall / F** at a PCK threshold (paper 000 Table 3 reports "Accuracy, Recall, F value"
  without defining them; this is the definition used here). Over GT persons with at least one labelled joint
  (``v > 0``), with ``s`` = the longer side of the person's GT box (the labelled keypoints' extent where there is
  no box) and ``thr`` = :attr:`Keypoints2DProtocol.pck_thr` (0.05, MMPose's PCK default): a keypoint is
  *emitted* when its predicted x, y are finite and its score is ``>= kp_score_thr`` (a NaN score counts as
  emitted); it is *correct* when emitted, labelled and ``‖p̂ − p‖ / s < thr``. Joints the GT does not label are
  not judged. Then ``kp_accuracy = Σ correct / Σ (emitted and labelled)`` (a precision: how many of the
  keypoints the method commits to are right), ``kp_recall = Σ correct / Σ labelled`` and
  ``kp_f = 2·A·R / (A + R)``, all pooled over persons. (Paper 000's own F values are not the harmonic mean of
  its accuracy and recall, e.g. 74.35 / 78.23 → 75.48, so its exact definition is unknown.)

**Robustness** (paper 000 Table 1, "Robustness testing": the fall in mAP under fast motion and occlusion):
``prepare`` adds, per episode, copies whose frames are perturbed in image space, so it works on real data:
motion blur (a directional line kernel, length a fraction of the person size, seeded angle) and occlusion
(seeded solid patches over a seeded subset of each person's labelled joints). Methods receive them through
``Episode.frames`` (ids ``<id>@blur``, ``<id>@occlusion``; targets unchanged). The drop metrics are clean minus
perturbed, in the headline metric's unit (AP as a fraction, PCKh in percentage points), on the same episodes.

**Per tempo** (paper 000 Table 3 reports slow- and fast-paced dance separately): where the scored episodes carry
more than one value of ``labels["tempo"]`` (the dance sets), the clean :data:`GROUP_METRICS` are also reported
per tempo as ``<metric>[<tempo>]`` (``oks_ap[slow]``, ``kp_f[fast]``, ...), each computed over that tempo's
episodes only: a COCO evaluation over their images alone, the ratios pooled over their persons, ``n`` their count
and the bootstrap drawn within the subset. Episodes without the label are in no group; one tempo gives none.

All values carry seeded bootstrap 95% CIs over episodes (images for still-image sets, videos for clips), the
drops paired (the same resampled episodes clean and perturbed). A missing prediction is a miss, not an error.

Kept as one module: one protocol whose preparation (perturbed copies), per-layout scoring rules (COCO, MPII,
PoseTrack) and subsets are read together.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from bench.core.errors import ConfigError, MethodError
from bench.metrics.bootstrap import resample_indices, unit_scores
from bench.core.hashing import stable_hash
from bench.metrics.coco import (
    CocoKeypointDetections,
    CocoKeypointGT,
    evaluate_keypoints,
)
from bench.metrics.posetrack_eval import JOINT_LABELS as POSEVAL_LABELS
from bench.metrics.posetrack_eval import GROUPS, APUnit, ap_over, ap_unit, get_cum
from bench.metrics.pck import (
    MPII_HEAD_SC_BIAS,
    MPII_MEAN_EXCLUDED,
    SEGMENT_TO_HEAD_SIZE,
    normalised_distances,
    pckh,
)
from bench.tasks import TASKS
from bench.tasks.base import ComplexitySection, TaskBase, scored_frames
from bench.tasks.poseval_frames import poseval_frames
from bench.tasks.perturbations import PERTURBATIONS, MotionBlur, Occlusion, PerturbedFrames
from bench.core.types import Episode, MetricSpec, MetricValue, Prediction

__all__ = [
    "GROUP_METRICS",
    "KEYPOINTS2D_METRICS",
    "coco_results",
    "PERTURBATIONS",
    "Keypoints2DProtocol",
    "Keypoints2DTask",
    "MotionBlur",
    "Occlusion",
    "PerturbedFrames",
]

_OKS_FIELDS = ("AP", "AP50", "AP75", "APm", "APl", "AR", "AR50", "AR75", "ARm", "ARl")
# the clean metrics also reported per tempo (``oks_ap[slow]``, ...) where the episodes have several tempos
GROUP_METRICS = ("oks_ap", "pckh@0.5", "kp_accuracy", "kp_recall", "kp_f")

# The metrics this task emits, primary first, as declared in bench.tasks.TASKS.
KEYPOINTS2D_METRICS: tuple[MetricSpec, ...] = tuple(TASKS["keypoints2d"].metrics)
_SPECS = {m.name: m for m in KEYPOINTS2D_METRICS}


@dataclass(frozen=True, slots=True)
class Keypoints2DProtocol:
    """Top-down keypoints scoring (see the module doc)."""

    person_boxes: str = "ground-truth"   # the boxes methods read; GT is the one supported (MMPose's log setting)
    pck_thr: float = 0.05                # kp_accuracy / kp_recall / kp_f: fraction of the GT box's longer side
    kp_score_thr: float = 0.0            # keypoints scoring below are not emitted (0: every finite keypoint)
    max_dets: int = 20                   # COCO keypoints' maxDets
    perturbations: tuple[str, ...] = PERTURBATIONS   # robustness copies prepare adds; () for none
    blur: MotionBlur = field(default_factory=MotionBlur)
    occlusion: Occlusion = field(default_factory=Occlusion)
    bootstrap_resamples: int = 1000      # PCKh and keypoint accuracy/recall/F (cheap ratios)
    oks_bootstrap_resamples: int = 200   # OKS AP/AR: one full COCO evaluation per resample and condition

    def __post_init__(self) -> None:
        if self.person_boxes != "ground-truth":
            raise ConfigError(f"keypoints2d person_boxes: only 'ground-truth' is supported, got {self.person_boxes!r}")
        if not (np.isfinite(self.pck_thr) and self.pck_thr > 0):
            raise ConfigError(f"keypoints2d pck_thr must be > 0, got {self.pck_thr!r}")
        unknown = [p for p in self.perturbations if p not in PERTURBATIONS]
        if unknown or len(set(self.perturbations)) != len(self.perturbations):
            raise ConfigError(f"keypoints2d perturbations: expected distinct names from {PERTURBATIONS}, got "
                              f"{self.perturbations!r}")
        for name in ("bootstrap_resamples", "oks_bootstrap_resamples", "max_dets"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(f"keypoints2d {name} must be >= 1, got {getattr(self, name)!r}")


# --------------------------------------------------------------------------------------------------- scoring tables


def _per_slot(meta: Any, key: str, t_n: int, p_n: int) -> np.ndarray | None:
    """``meta[key]`` as a ``(T, P)`` array: (T, P) as stored, or (P,) for a still image (T = 1)."""
    v = meta.get(key) if hasattr(meta, "get") else None
    if v is None:
        return None
    a = np.asarray(v)
    if a.shape == (t_n, p_n):
        return a
    if t_n == 1 and a.shape == (p_n,):
        return a[None]
    return None


@dataclass(frozen=True, slots=True, eq=False)
class _Scores:
    """One evaluation of a set of units: the ten COCO numbers (None for a layout without OKS sigmas) and the
    ratio metrics, with their bootstrap resamples (None when not resampled)."""

    n: int                                          # scoring units (images or videos)
    ratio: dict[str, Any]                           # pckh@0.5, kp_accuracy, kp_recall, kp_f
    oks: np.ndarray | None = None                   # (10,) COCO stats, -1 undefined
    oks_draws: np.ndarray | None = None             # (R, 10), NaN where undefined
    ratio_draws: dict[str, Any] | None = None
    tables: dict[str, Any] = field(default_factory=dict)    # per-joint tables (conditions only)
    sums: dict[str, np.ndarray] | None = None       # per-unit counts the ratios pool (conditions only)


@dataclass(frozen=True, slots=True, eq=False)
class _Evaluation:
    """Everything :meth:`Keypoints2DTask.score` and :meth:`~Keypoints2DTask.extras` report from."""

    ids: list[str]                                  # scored source episodes, in order
    first: Episode                                  # the first of them (its layout is every one's)
    conditions: dict[str, _Scores]                  # "none" (clean) and each perturbation
    use_area: bool                                  # OKS scale from the annotated areas
    head_sources: list[str]                         # where the PCKh head sizes came from
    tempo: dict[str, _Scores]                       # the clean condition per tempo, where there are several
    unit_values: dict[str, np.ndarray] = field(default_factory=dict)   # ranked metrics on each unit alone
    poseval: dict[str, Any] | None = None           # clean poseval AP: total, per joint, resampled totals


@dataclass(eq=False)
class _Unit:
    """One episode's scoring arrays (its scored frames only): GT and detections for OKS, persons for PCK."""

    n_images: int
    gt_img: np.ndarray          # (N,) local image index
    gt_kp: np.ndarray           # (N, J, 3)
    gt_box: np.ndarray          # (N, 4)
    gt_area: np.ndarray         # (N,) NaN where the dataset has none
    gt_crowd: np.ndarray        # (N,) bool
    gt_numkp: np.ndarray        # (N,)
    slots: np.ndarray           # (S, 2) (t, p) of the persons with >= 1 labelled joint
    tgt: np.ndarray             # (S, J, 2)
    vis: np.ndarray             # (S, J) bool labelled
    norm: np.ndarray            # (S,) PCK normaliser: GT box longer side, NaN where none
    head: np.ndarray            # (S,) PCKh head size, NaN where none
    head_source: str = ""
    det_img: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    det_kp: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 2)))
    det_score: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pred: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))   # (S, J, 3) at the slots


def _tempo_groups(clean: Sequence[Episode]) -> dict[str, np.ndarray]:
    """``{tempo: indices into clean}`` by ``labels["tempo"]``, sorted by tempo; empty unless the episodes carry
    more than one tempo (episodes without the label are in no group)."""
    tempos = [str(ep.labels["tempo"]) if "tempo" in ep.labels else None for ep in clean]
    names = sorted({t for t in tempos if t is not None})
    if len(names) < 2:
        return {}
    return {g: np.flatnonzero([t == g for t in tempos]) for g in names}


def _gt_unit(ep: Episode) -> _Unit:
    if ep.joints2d is None:
        raise ConfigError(f"episode {ep.id!r} of {ep.dataset!r} has no joints2d; keypoints2d needs 2D targets")
    j = np.asarray(ep.joints2d, dtype=np.float64)                               # (T, P, J, 3)
    t_n, p_n, k = j.shape[:3]
    boxes = np.asarray(ep.boxes, dtype=np.float64) if ep.boxes is not None else np.full((t_n, p_n, 4), np.nan)
    area = _per_slot(ep.meta, "area", t_n, p_n)
    crowd = _per_slot(ep.meta, "iscrowd", t_n, p_n)
    numkp = _per_slot(ep.meta, "num_keypoints", t_n, p_n)
    heads = None                                                                # (T, P, 4) xywh px
    hb = ep.head_boxes
    if hb is not None and np.asarray(hb).shape == (t_n, p_n, 4):
        heads = np.asarray(hb, dtype=np.float64)
    names = ep.skeleton.joints
    seg = ("head_top" in names and "upper_neck" in names)
    ht, un = (names.index("head_top"), names.index("upper_neck")) if seg else (-1, -1)
    frames = scored_frames(ep)
    g: dict[str, list] = {k_: [] for k_ in ("img", "kp", "box", "area", "crowd", "numkp")}
    s: dict[str, list] = {k_: [] for k_ in ("slot", "tgt", "vis", "norm", "head")}
    sources: set[str] = set()
    for i, t in enumerate(frames):
        for p in range(p_n):
            kp = j[t, p]
            lab = (kp[:, 2] > 0) & np.isfinite(kp[:, :2]).all(-1)
            box = boxes[t, p]
            has_box = bool(np.isfinite(box).all() and box[2] > 0 and box[3] > 0)
            if not (lab.any() or has_box):
                continue                                                        # an empty slot
            if not has_box:
                lo, hi = kp[lab, :2].min(0), kp[lab, :2].max(0)
                box = np.array([lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]])
            clean = np.zeros((k, 3))
            clean[lab] = kp[lab]
            g["img"].append(i)
            g["kp"].append(clean)
            g["box"].append(box)
            g["area"].append(float(area[t, p]) if area is not None else np.nan)
            g["crowd"].append(bool(crowd[t, p]) if crowd is not None else False)
            g["numkp"].append(int(numkp[t, p]) if numkp is not None else int(lab.sum()))
            if not lab.any():
                continue
            side = max(box[2], box[3])
            head = np.nan
            if heads is not None and np.isfinite(heads[t, p]).all():
                head = MPII_HEAD_SC_BIAS * float(np.hypot(heads[t, p, 2], heads[t, p, 3]))
                sources.add("head boxes (0.6 x diagonal)")
            elif seg and lab[ht] and lab[un]:
                head = SEGMENT_TO_HEAD_SIZE * float(np.linalg.norm(kp[ht, :2] - kp[un, :2]))
                sources.add(f"{SEGMENT_TO_HEAD_SIZE} x the head_top-upper_neck segment (substitute calibrated to the "
                            "official head size)")
            s["slot"].append((t, p))
            s["tgt"].append(np.where(lab[:, None], kp[:, :2], 0.0))
            s["vis"].append(lab)
            s["norm"].append(side if side > 0 else np.nan)
            s["head"].append(head if head > 0 else np.nan)
    n = len(g["img"])
    m = len(s["slot"])
    return _Unit(
        n_images=len(frames), gt_img=np.asarray(g["img"], np.int64), gt_kp=np.asarray(g["kp"]).reshape(n, k, 3),
        gt_box=np.asarray(g["box"]).reshape(n, 4), gt_area=np.asarray(g["area"], np.float64),
        gt_crowd=np.asarray(g["crowd"], bool), gt_numkp=np.asarray(g["numkp"], np.int64),
        slots=np.asarray(s["slot"], np.int64).reshape(m, 2), tgt=np.asarray(s["tgt"]).reshape(m, k, 2),
        vis=np.asarray(s["vis"], bool).reshape(m, k), norm=np.asarray(s["norm"], np.float64),
        head=np.asarray(s["head"], np.float64), head_source=", ".join(sorted(sources)),
        pred=np.full((m, k, 3), np.nan))


def _prediction_arrays(ep: Episode, pred: Prediction) -> tuple[np.ndarray, np.ndarray | None]:
    """``pred``'s keypoints ``(T, P, K, 3)`` (x, y, score; a missing score channel as NaN) and person scores
    ``(T, P)`` or None, checked against the person boxes of ``ep``."""
    t_n, p_n, k = np.asarray(ep.joints2d).shape[:3]
    pj = np.asarray(pred.joints2d, dtype=np.float64)
    if pj.ndim != 4 or pj.shape[:3] != (t_n, p_n, k) or pj.shape[3] not in (2, 3):
        raise MethodError(f"episode {ep.id!r}: expected joints2d of shape ({t_n}, {p_n}, {k}, 3) (one slot per "
                          f"person box, layout {ep.skeleton.name}), got {pj.shape}")
    if pj.shape[3] == 2:
        pj = np.concatenate([pj, np.full(pj.shape[:3] + (1,), np.nan)], axis=-1)
    ps = None if pred.scores is None else np.asarray(pred.scores, dtype=np.float64)
    if ps is not None and ps.shape != (t_n, p_n):
        raise MethodError(f"episode {ep.id!r}: expected person scores of shape ({t_n}, {p_n}), got {ps.shape}")
    return pj, ps


def _detections(pj: np.ndarray, ps: np.ndarray | None, frames: np.ndarray):
    """``(i, t, p, xy (K, 2), score)`` of every detection: each scored frame ``frames[i] = t`` and person box ``p`` with
    a finite keypoint; the score is the person score, else the mean keypoint score, else 1."""
    for i, t in enumerate(frames):
        for p in range(pj.shape[1]):
            xy = pj[t, p, :, :2]
            if not np.isfinite(xy).any():
                continue                                                        # no detection in this box
            score = ps[t, p] if ps is not None else np.nan
            if not np.isfinite(score):
                kp_s = pj[t, p, :, 2][np.isfinite(pj[t, p, :, 2])]
                score = float(kp_s.mean()) if kp_s.size else 1.0
            yield i, t, p, xy, score


def coco_results(episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> list[dict[str, object]]:
    """The standard COCO keypoint results (``{image_id, category_id 1, keypoints [x, y, v] x K, score}`` per
    detection) of a keypoints2d run on a COCO-format set: the detections this task scores, one per person box
    with a prediction; ``v`` is the keypoint's score (0 where missing; a missing point is written at 0, 0)."""
    by_id = {p.episode_id: p for p in predictions}
    out: list[dict[str, object]] = []
    for ep in episodes:
        if ep.condition:                     # the task's perturbed copies are not images of the set
            continue
        image_id = ep.meta.get("image_id") if hasattr(ep.meta, "get") else None
        if image_id is None or ep.num_frames != 1:
            raise ConfigError(f"episode {ep.id!r} of {ep.dataset!r} is not a COCO image (no image_id); COCO results "
                              "need a keypoints2d run on a COCO-format dataset")
        pred = by_id.get(ep.id)
        if pred is None or pred.joints2d is None:
            continue
        pj, ps = _prediction_arrays(ep, pred)
        for _, t, p, xy, score in _detections(pj, ps, np.arange(pj.shape[0])):
            ok = np.isfinite(xy).all(axis=1)
            v = np.where(ok, np.nan_to_num(pj[t, p, :, 2], nan=1.0), 0.0)
            kp = np.stack([np.where(ok, xy[:, 0], 0.0), np.where(ok, xy[:, 1], 0.0), v], axis=1)
            out.append({"image_id": int(image_id), "category_id": 1, "keypoints": [float(x) for x in kp.reshape(-1)],
                        "score": float(score)})
    return out


def _with_predictions(unit: _Unit, ep: Episode, pred: Prediction | None) -> _Unit:
    """``unit`` with detections and slot predictions from ``pred`` (None: every person missed)."""
    if pred is None or pred.joints2d is None:
        return unit
    k = np.asarray(ep.joints2d).shape[2]
    pj, ps = _prediction_arrays(ep, pred)
    img, kps, scores = [], [], []
    for i, _, _, xy, score in _detections(pj, ps, scored_frames(ep)):
        img.append(i)
        kps.append(xy)
        scores.append(score)
    slot_pred = pj[unit.slots[:, 0], unit.slots[:, 1]] if len(unit.slots) else unit.pred
    return replace(unit, det_img=np.asarray(img, np.int64), det_kp=np.asarray(kps).reshape(len(img), k, 2),
                   det_score=np.asarray(scores, np.float64), pred=slot_pred)


# --------------------------------------------------------------------------------------------------- the task


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, np.ndarray) and x.ndim == 0:
        x = x.item()
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_json_safe(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    if isinstance(x, (float, np.floating)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


class Keypoints2DTask(TaskBase):
    # paper 000 Table 1 compares parameters and FLOPs with HRNet-W32's
    complexity = ComplexitySection(reference="hrnet-w32",
                                   paper_names={"mc-hrnet-am": "MC-HRNet-AM", "hrnet-w32": "HRNet-W32"})
    """Top-down 2D keypoints with GT boxes: COCO OKS, PCKh@0.5, keypoint accuracy/recall/F, robustness drops."""

    spec = TASKS["keypoints2d"]
    streaming = "stored"          # top-down keypoints are per frame

    def __init__(self, protocol: Keypoints2DProtocol | None = None):
        self.protocol = protocol or Keypoints2DProtocol()

    def protocol_hash(self) -> str:
        # v2: per-tempo values of GROUP_METRICS (``oks_ap[slow]``, ...) where the episodes have several tempos
        # v3: the head-size substitute calibrated to the official MPII head size (0.75 x the segment)
        # v4: poseval_ap (PoseTrack's own AP) where the layout has poseval's joints and every GT person a head box
        return stable_hash({"task": "keypoints2d", "v": 4, "metrics": list(_SPECS), "groups": {"tempo": GROUP_METRICS},
                            **asdict(self.protocol)})

    def inputs_hash(self) -> str:
        p = self.protocol
        return stable_hash({"task": "keypoints2d", "v": 1, "boxes": p.person_boxes, "perturbations": p.perturbations,
                            "blur": asdict(p.blur), "occlusion": asdict(p.occlusion)})

    def prepare(self, episodes: Sequence[Episode], seed: int) -> list[Episode]:
        """Each episode as it is, followed by one perturbed copy per protocol perturbation (episodes with no
        scored frame get none: there is nothing to score on them)."""
        out = []
        for ep in episodes:
            if ep.joints2d is None:
                raise ConfigError(f"episode {ep.id!r} of {ep.dataset!r} has no joints2d; keypoints2d needs 2D "
                                  "keypoint targets")
            out.append(ep)
            if not self.protocol.perturbations or not len(scored_frames(ep)):
                continue
            if ep.frames is None:
                raise ConfigError(f"episode {ep.id!r} of {ep.dataset!r} has no frames to perturb; pass "
                                  "Keypoints2DProtocol(perturbations=()) to score without robustness copies")
            for kind in self.protocol.perturbations:
                frames = PerturbedFrames(ep.frames, kind, ep, seed, self.protocol.blur, self.protocol.occlusion)
                out.append(replace(ep, id=f"{ep.id}@{kind}", frames=frames, source_id=ep.id,
                                   condition={"perturbation": kind}))
        return out

    # ----------------------------------------------------------------------------------------------- scoring

    def _conditions(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]):
        """(source ids, their clean episodes, {condition: [unit per source id]}) of the episodes with scored
        frames."""
        by_id = {p.episode_id: p for p in predictions}
        clean = [ep for ep in episodes if "perturbation" not in ep.condition and len(scored_frames(ep))]
        if not clean:
            raise MethodError("no keypoints2d episodes with scored (labelled) frames to score")
        layouts = {ep.skeleton.name for ep in clean}
        if len(layouts) > 1:
            raise ConfigError(f"keypoints2d scores one joint layout at a time, got {sorted(layouts)}")
        gt = {ep.id: _gt_unit(ep) for ep in clean}
        ids = list(gt)
        conds: dict[str, list[_Unit]] = {"none": [_with_predictions(gt[ep.id], ep, by_id.get(ep.id)) for ep in clean]}
        pert: dict[str, dict[str, Episode]] = {}
        for ep in episodes:
            kind = ep.condition.get("perturbation")
            if kind is not None:
                pert.setdefault(kind, {})[ep.source_id] = ep
        for kind in self.protocol.perturbations:
            eps = pert.get(kind, {})
            if all(i in eps for i in ids):  # a partial set (e.g. --limit before prepare) has no paired drop
                conds[kind] = [_with_predictions(gt[i], eps[i], by_id.get(eps[i].id)) for i in ids]
        return ids, clean, conds

    def _oks(self, units: list[_Unit], idx: np.ndarray, sigmas: np.ndarray, use_area: bool) -> np.ndarray:
        """The ten COCO numbers ``(10,)`` (-1 where undefined) over the units ``idx`` (repeats allowed)."""
        offs = np.cumsum([0] + [units[i].n_images for i in idx])

        def cat(name: str) -> np.ndarray:
            return np.concatenate([getattr(units[i], name) for i in idx])

        gt_img = np.concatenate([units[i].gt_img + offs[r] for r, i in enumerate(idx)])
        det_img = np.concatenate([units[i].det_img + offs[r] for r, i in enumerate(idx)])
        n = len(gt_img)
        gt = CocoKeypointGT(image_ids=np.arange(offs[-1]), image_id=gt_img, ann_id=np.arange(1, n + 1),
                            keypoints=cat("gt_kp"), bbox=cat("gt_box"), area=cat("gt_area"), iscrowd=cat("gt_crowd"),
                            num_keypoints=cat("gt_numkp"))
        k = units[0].gt_kp.shape[1]
        dets = CocoKeypointDetections(image_id=det_img, keypoints=np.concatenate(
            [units[i].det_kp.reshape(-1, k, 2) for i in idx]), score=cat("det_score"))
        stats = evaluate_keypoints(gt, dets, sigmas=sigmas, use_area=use_area, max_dets=self.protocol.max_dets)
        return stats.as_array()

    def _ratios(self, units: list[_Unit], mpii: bool) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Per-unit sums ``(U,)`` for the ratio metrics, and the pooled per-joint tables for extras."""
        thr, sthr = self.protocol.pck_thr, self.protocol.kp_score_thr
        excluded = MPII_MEAN_EXCLUDED if mpii else ()
        sums = {k: np.zeros(len(units)) for k in ("h_hit", "h_cnt", "correct", "emitted", "labelled")}
        all_h = {"pred": [], "tgt": [], "vis": [], "head": []}
        dropped = 0
        for u, unit in enumerate(units):
            if not len(unit.slots):
                continue
            ok = np.isfinite(unit.head)
            dropped += int((~ok).sum())
            if ok.any():
                r = pckh(unit.pred[ok, :, :2], unit.tgt[ok], unit.vis[ok], unit.head[ok], thr=0.5, excluded=excluded)
                keep = np.ones(r.counts.shape[0], bool)
                keep[list(excluded)] = False
                hits = np.rint(np.nan_to_num(r.per_joint) * r.counts / 100.0)
                sums["h_hit"][u], sums["h_cnt"][u] = hits[keep].sum(), r.counts[keep].sum()
                for key, arr in (("pred", unit.pred[ok, :, :2]), ("tgt", unit.tgt[ok]), ("vis", unit.vis[ok]),
                                 ("head", unit.head[ok])):
                    all_h[key].append(arr)
            good = np.isfinite(unit.norm)
            if good.any():
                d, mask = normalised_distances(unit.pred[good, :, :2], unit.tgt[good], unit.vis[good],
                                               unit.norm[good])
                score = unit.pred[good, :, 2]
                emitted = mask & np.isfinite(unit.pred[good, :, :2]).all(-1) & ~(score < sthr)
                with np.errstate(invalid="ignore"):
                    correct = emitted & (d < np.float32(thr))
                sums["correct"][u], sums["emitted"][u] = correct.sum(), emitted.sum()
                sums["labelled"][u] = mask.sum()
        tables: dict[str, Any] = {"pckh_dropped_persons": dropped}
        if all_h["pred"]:
            r = pckh(*(np.concatenate(all_h[k]) for k in ("pred", "tgt", "vis", "head")), thr=0.5, excluded=excluded)
            tables["pckh_per_joint"] = r.per_joint
            tables["pckh_groups"] = r.groups
        return sums, tables

    @staticmethod
    def _ratio_values(s: dict[str, np.ndarray], idx: np.ndarray) -> dict[str, np.ndarray]:
        """Ratio metrics for each row of ``idx (R, U)`` (or a single ``(U,)``); NaN where undefined."""
        g = {k: v[idx].sum(axis=-1) for k, v in s.items()}
        with np.errstate(invalid="ignore", divide="ignore"):
            acc = g["correct"] / g["emitted"]
            rec = g["correct"] / g["labelled"]
            f = np.where(acc + rec > 0, 2 * acc * rec / (acc + rec), np.where(np.isfinite(acc + rec), 0.0, np.nan))
            return {"pckh@0.5": np.where(g["h_cnt"] > 0, 100.0 * g["h_hit"] / g["h_cnt"], np.nan),
                    "kp_accuracy": np.where(g["emitted"] > 0, acc, np.where(g["labelled"] > 0, 0.0, np.nan)),
                    "kp_recall": rec, "kp_f": f}

    def _evaluate(self, episodes: Sequence[Episode], predictions: Sequence[Prediction], seed: int,
                  resample: bool = True):
        ids, clean_eps, conds = self._conditions(episodes, predictions)
        first = clean_eps[0]
        p = self.protocol
        sk = first.skeleton
        n_u = len(ids)
        draws = resample_indices(n_u, p.bootstrap_resamples, seed)
        oks_draws = resample_indices(n_u, p.oks_bootstrap_resamples, seed)
        full = np.arange(n_u)
        clean_units = conds["none"]
        use_area = bool(all(np.isfinite(u.gt_area).all() for u in clean_units))
        sigmas = None if sk.sigmas is None else np.asarray(sk.sigmas)

        def oks(units: list[_Unit], idx: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
            """The ten COCO numbers over ``idx`` and, resampling, over each row of ``rows``."""
            if sigmas is None:
                return None, None
            stats = self._oks(units, idx, sigmas, use_area)
            if not resample:
                return stats, None
            # -1 (no GT in an area range of that resample) is undefined, not a value
            st = np.stack([self._oks(units, row, sigmas, use_area) for row in rows])
            return stats, np.where(st > -1, st, np.nan)

        out: dict[str, _Scores] = {}
        for c, units in conds.items():
            sums, tables = self._ratios(units, sk.name == "mpii16")
            stats, stats_draws = oks(units, full, oks_draws)
            out[c] = _Scores(n_u, self._ratio_values(sums, full), stats, stats_draws,
                             self._ratio_values(sums, draws) if resample else None, tables, sums)
        groups = {}
        clean_sums = out["none"].sums
        for g, idx in _tempo_groups(clean_eps).items():
            # the clean condition over the subset only: a COCO evaluation over that tempo's images, the ratios
            # pooled over its episodes; resamples drawn within the subset (seeded by the group's name)
            rng = np.random.default_rng([seed & 0xFFFFFFFF, zlib.crc32(f"tempo={g}".encode())])
            g_draws = idx[rng.integers(0, len(idx), size=(p.bootstrap_resamples, len(idx)))]
            g_oks_draws = idx[rng.integers(0, len(idx), size=(p.oks_bootstrap_resamples, len(idx)))]
            stats, stats_draws = oks(clean_units, idx, g_oks_draws)
            groups[g] = _Scores(len(idx), self._ratio_values(clean_sums, idx), stats, stats_draws,
                                self._ratio_values(clean_sums, g_draws) if resample else None)
        head_src = sorted({u.head_source for u in clean_units if u.head_source})
        poseval = self._poseval(clean_eps, predictions, oks_draws if resample else None)
        unit_values: dict[str, np.ndarray] = {}
        if resample:     # the ranked metrics on each unit alone (clean condition), for paired tests across records
            unit_values["pckh@0.5"] = self._ratio_values(clean_sums, full[:, None])["pckh@0.5"]
            if sigmas is not None:
                own = np.array([self._oks(clean_units, np.array([u]), sigmas, use_area)[0] for u in full])
                unit_values["oks_ap"] = np.where(own > -1, own, np.nan)
        return _Evaluation(ids, first, out, use_area, head_src, groups, unit_values, poseval)

    @staticmethod
    def _poseval(clean: Sequence[Episode], predictions: Sequence[Prediction],
                 draws: np.ndarray | None) -> dict[str, Any] | None:
        """poseval's AP over the clean episodes (one :class:`APUnit` per video) and over each row of ``draws``;
        None where the layout or the annotations do not support it (module doc)."""
        by_id = {p.episode_id: p for p in predictions}
        units: list[APUnit] = []
        for ep in clean:
            pred = by_id.get(ep.id)
            frames = poseval_frames(ep, None if pred is None else _prediction_arrays(ep, pred)[0])
            if frames is None:
                return None
            units.append(ap_unit(frames))
        ap, pre, rec = ap_over(units)
        totals = (None if draws is None else
                  np.array([ap_over([units[i] for i in row])[0][-1] for row in draws]))
        return {"ap": ap, "precision": pre, "recall": rec, "draws": totals}

    def score(self, episodes: Sequence[Episode], predictions: Sequence[Prediction], seed: int) -> list[MetricValue]:
        ev = self._evaluate(episodes, predictions, seed)
        ids, first, res, head_src, groups = ev.ids, ev.first, ev.conditions, ev.head_sources, ev.tempo
        p = self.protocol
        n = len(ids)
        unit = "image" if all(ep.fps == 0 for ep in episodes if ep.id in set(ids)) else "video"  # fps 0: stills
        boxes = "top-down, ground-truth person boxes (MMPose log setting; detector boxes score lower)"
        oks_scale = ("OKS scale = annotated segment area" if ev.use_area
                     else "OKS scale = 0.53 x GT box w x h (xtcocotools use_area=False: the set has no area)")

        def clean_values(r: _Scores) -> dict[str, tuple[float, np.ndarray, str]]:
            """The clean-condition metrics of one evaluation ``r`` (all scored episodes, or one group's)."""
            v: dict[str, tuple[float, np.ndarray, str]] = {}
            if r.oks is not None:
                for i, f in enumerate(_OKS_FIELDS):
                    if r.oks[i] > -1:
                        v[f"oks_{f.lower()}"] = (r.oks[i], r.oks_draws[:, i],
                                                 f"{_SPECS[f'oks_{f.lower()}'].description}; {oks_scale}; {boxes}")
            if r is clean and ev.poseval is not None and np.isfinite(ev.poseval["ap"][-1]):
                v["poseval_ap"] = (ev.poseval["ap"][-1], ev.poseval["draws"],
                                   "poseval evaluateAP (PoseTrack's own AP): PCKh 0.5 inclusive with the GT head "
                                   "boxes, assignGTmulti matching, VOC AP per joint, mean over its 15 joints; "
                                   f"ignore regions applied; {boxes}")
            if np.isfinite(r.ratio["pckh@0.5"]):
                v["pckh@0.5"] = (r.ratio["pckh@0.5"], r.ratio_draws["pckh@0.5"],
                                 f"PCKh@0.5 (d < 0.5, MMPose), head size from {' and '.join(head_src)}; "
                                 + ("MPII mean without pelvis/thorax" if first.skeleton.name == "mpii16"
                                    else "all joints") + f"; count-weighted; {boxes}")
            for name in ("kp_accuracy", "kp_recall", "kp_f"):
                if np.isfinite(r.ratio[name]):
                    what = (f"PCK threshold {p.pck_thr:g} x GT box longer side (strict <), keypoint score >= "
                            f"{p.kp_score_thr:g} emitted; pooled over labelled joints; {boxes}")
                    v[name] = (r.ratio[name], r.ratio_draws[name], what)
            return v

        clean = res["none"]
        values = clean_values(clean)
        counts = dict.fromkeys(values, n)
        for g, r in groups.items():
            subset = (f"tempo subset: the {r.n} of {n} {unit}s with labels['tempo'] == {g!r} (metric computed "
                      f"over that subset only; resampled within it)")
            for name, (value, stats, proto) in clean_values(r).items():
                if name in GROUP_METRICS:
                    values[f"{name}[{g}]"] = (value, stats, f"{proto}; {subset}")
                    counts[f"{name}[{g}]"] = r.n
        for kind in p.perturbations:
            if kind not in res:
                continue
            pr = res[kind]
            what = (f"motion blur, line kernel {p.blur.length_frac:g} x median person box side, seeded angle"
                    if kind == "blur" else
                    f"occlusion, solid patches {p.occlusion.size_frac:g} x box side over {p.occlusion.joint_frac:g} "
                    "of each person's labelled joints")
            if "oks_ap" in values:
                values[f"oks_ap_{kind}_drop"] = (clean.oks[0] - pr.oks[0], clean.oks_draws[:, 0] - pr.oks_draws[:, 0],
                                                 f"{what}; paired resamples; {boxes}")
                counts[f"oks_ap_{kind}_drop"] = n
            if "pckh@0.5" in values:
                values[f"pckh_{kind}_drop"] = (clean.ratio["pckh@0.5"] - pr.ratio["pckh@0.5"],
                                               clean.ratio_draws["pckh@0.5"] - pr.ratio_draws["pckh@0.5"],
                                               f"{what}; paired resamples; {boxes}")
                counts[f"pckh_{kind}_drop"] = n
        out = []
        for spec in KEYPOINTS2D_METRICS:
            # each declared metric, then its per-tempo values (``oks_ap[fast]``, ``oks_ap[slow]``), as fusion orders
            # its per-category ones
            for name in (spec.name, *(f"{spec.name}[{g}]" for g in groups)):
                if name not in values:
                    continue
                value, stats, proto = values[name]
                stats = np.asarray(stats, dtype=np.float64)
                stats = stats[np.isfinite(stats)]         # resamples where the metric is undefined are left out
                lo, hi = ((float(np.quantile(stats, 0.025)), float(np.quantile(stats, 0.975))) if stats.size
                          else (None, None))
                per_unit = None
                if name in ev.unit_values:      # the clean ranked metrics, unit by unit, on the shared resamples
                    draws = (clean.oks_draws[:, 0] if name == "oks_ap" else clean.ratio_draws[name])
                    per_unit = unit_scores(ids, ev.unit_values[name], draws, seed)
                out.append(MetricValue(name, float(value), spec.direction, spec.unit, n=counts[name], ci_low=lo,
                                       ci_high=hi, unit_of_analysis=unit, protocol=f"{spec.description}; {proto}",
                                       per_unit=per_unit))
        return out

    def values(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> dict[str, float]:
        """The clean metrics' values without resampling (COCO numbers, PCKh, keypoint ratios, poseval AP)."""
        ev = self._evaluate(episodes, predictions, 0, resample=False)
        r = ev.conditions["none"]
        out: dict[str, float] = {}
        if r.oks is not None:
            out.update({f"oks_{f.lower()}": float(v) for f, v in zip(_OKS_FIELDS, r.oks) if v > -1})
        if ev.poseval is not None and np.isfinite(ev.poseval["ap"][-1]):
            out["poseval_ap"] = float(ev.poseval["ap"][-1])
        out.update({k: float(v) for k, v in r.ratio.items() if np.isfinite(v)})
        return out

    def startable(self, episode: Episode) -> np.ndarray | None:
        """A sparsely labelled video (PoseTrack18 val): the labelled frames, the only ones with person boxes for a
        top-down method, so the only ones it can start on."""
        lab = episode.labelled
        if lab is None or np.asarray(lab, dtype=bool).all():
            return None
        return np.asarray(lab, dtype=bool)

    def stream(self, episode: Episode, prediction: Prediction, used: np.ndarray) -> Prediction:
        """Top-down keypoints are per frame: at frame ``i`` each person (by track id, else by slot) gets what was
        predicted for that person at frame ``used[i]``, nothing where the person was not there or ``used[i]`` is
        -1 (:mod:`bench.tasks.streaming`); on a sparsely labelled video ``used`` names labelled frames only
        (:meth:`startable`)."""
        pj, ps = _prediction_arrays(episode, prediction)
        t_n, p_n = pj.shape[:2]
        used = np.asarray(used, dtype=np.int64)
        if used.shape != (t_n,) or (used >= t_n).any():
            raise ConfigError(f"episode {episode.id!r}: expected one source frame per frame ({t_n}), got {used.shape}")
        can = self.startable(episode)
        if can is not None and not can[used[used >= 0]].all():
            raise ConfigError(f"episode {episode.id!r} of {episode.dataset} labels only some frames: top-down methods "
                              "get person boxes there only, so outputs can come from those frames only")
        tracks = (np.asarray(episode.track_ids) if episode.track_ids is not None
                  else np.broadcast_to(np.arange(p_n), (t_n, p_n)))
        out = np.full_like(pj, np.nan)
        sc = None if ps is None else np.full_like(ps, np.nan)
        for i in range(t_n):
            j = used[i]
            if j < 0:
                continue
            for p in range(p_n):
                k = tracks[i, p]
                q = np.flatnonzero(tracks[j] == k) if k >= 0 else np.zeros(0, np.int64)
                if len(q):
                    out[i, p] = pj[j, q[0]]
                    if sc is not None:
                        sc[i, p] = ps[j, q[0]]
        return replace(prediction, joints2d=out, scores=sc)

    def extras(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> dict[str, object]:
        """Per condition: the ten COCO numbers (-1 undefined), per-joint PCKh, the ratio metrics; the same clean
        numbers per tempo where the episodes have several; the protocol."""
        ev = self._evaluate(episodes, predictions, 0, resample=False)
        conditions = {}
        for c, r in ev.conditions.items():
            entry: dict[str, Any] = dict(r.ratio)
            if r.oks is not None:
                entry["oks"] = dict(zip(_OKS_FIELDS, r.oks))
            entry.update(r.tables)
            if c == "none" and ev.poseval is not None:
                entry["poseval"] = {k: dict(zip((*POSEVAL_LABELS, "total"), ev.poseval[k]))
                                    for k in ("ap", "precision", "recall")}
                entry["poseval"]["ap_columns"] = dict(zip((*(g for g, _ in GROUPS), "total"),
                                                          get_cum(ev.poseval["ap"])))
            conditions["clean" if c == "none" else c] = entry
        tempo = {g: {"n": r.n, **r.ratio, **({"oks": dict(zip(_OKS_FIELDS, r.oks))} if r.oks is not None else {})}
                 for g, r in ev.tempo.items()}
        first = ev.first
        return _json_safe({"layout": first.skeleton.name, "joints": list(first.skeleton.joints),
                           "oks_use_area": ev.use_area, "head_size": ev.head_sources, "conditions": conditions,
                           **({"clean_by_tempo": tempo} if tempo else {}), "protocol": asdict(self.protocol)})
