"""Suites: declared lists of cells.

- ``default``: the fusion slice on the real AIST++ sample (what ``make demo`` runs).
- ``smoke``: every method on every dataset it applies to, on the small datasets; CI runs it and gates on it
  with ``bench regress`` (under 15 minutes on 2 cores).
- ``full``: the smoke cells plus the larger simulated sets; it builds the published leaderboards and, like
  every suite, resumes cell by cell (stored cells with a matching key are skipped).
"""

from __future__ import annotations

from bench.core.errors import ConfigError
from bench.run.runner import Cell

__all__ = ["SUITES", "get_suite", "COVERAGE", "FULL_ONLY"]

FUSION = ("hold-last", "ekf", "ekf-ca")
LEARNED_FUSION = ("dlsam", "dlsam-m4", "dlsam-m4-keep", "dlspf")   # dlsam-m4-keep reuses dlsam-m4's training
ACTION_SKELETON = ("skeleton-cnn", "knn-dtw", "majority")
ANGLES = ("angles-raw", "angles-sparse", "angles-ekf")

# (method, dataset, task, split): every method on every dataset it applies to. A contract test checks that
# each registered method appears, so a new method cannot be left out of the tables by accident.
COVERAGE: tuple[tuple, ...] = (
    *((m, "aistpp", "fusion", None) for m in FUSION),                       # real AIST++: no training data
    *((m, "dlsam-sim", "fusion", "dlsam-1-2") for m in FUSION + LEARNED_FUSION),
    *((m, "cad60-sim", "action", "loso") for m in ACTION_SKELETON),
    *((m, "cad60-sim", "joint-angles", "loso") for m in ANGLES),
    ("pose-tracker", "posetrack18", "tracking", "val"),                    # real PoseTrack18 frames
    *(("blazepose", d, "keypoints2d", None) for d in ("coco", "mpii", "posetrack18")),   # real images
    # the box-only floor of top-down keypoints: the mean pose of the real COCO sample's people, in each GT box
    *(("mean-pose", d, "keypoints2d", None, None, "coco") for d in ("mpii", "posetrack18")),
)
# Larger sets for the published tables only (minutes each on 2 cores).
FULL_ONLY: tuple[tuple, ...] = (   # (method, dataset, task, split[, limit[, pretrain[, preset]]])
    *((m, "kard-sim", "action", "loso") for m in ACTION_SKELETON),
    # paper 003's service-robot activities (Hello, Stop, Call, Pointing, Going, Coming, No Activity), and its
    # 75/25 protocol beside leave-one-subject-out on every skeleton set
    *((m, "service-sim", "action", "loso") for m in ACTION_SKELETON),
    *((m, d, "action", "random-75-25") for d in ("cad60-sim", "kard-sim", "service-sim") for m in ACTION_SKELETON),
    *((m, d, "joint-angles", "loso") for d in ("gestures-sim", "kard-sim") for m in ANGLES),
    *((m, "dance-sim", "tracking", "random-80-20") for m in ("pose-tracker", "detr-cmac")),
    # the simple tracker on real per-frame poses (paper 000's baseline: BlazePose or MC-HRNet-AM, OKS + Hungarian)
    ("pose-tracker", "posetrack18", "tracking", "val", None, None, "blazepose"),
    *(("pose-tracker", "dance-sim", "tracking", "random-80-20", None, None, p) for p in ("blazepose", "mc_hrnet_am")),
    ("blazepose", "dance-sim", "keypoints2d", "random-80-20"),           # the learned models' 10 test videos
    # dense trajectories on the rendered elderly-gesture videos (paper 002 section 4)
    *((m, "gestures-sim", "action", "loso") for m in ("dt-bovw", "dt-vlad", "dt-fisher", "dt-bovw-bbox",
                                                       "dt-vlad-bbox", "dt-fisher-bbox")),
    # learned keypoint models: train on the simulated dance videos, test on held-out ones and on real images
    *((m, "dance-sim", "keypoints2d", "random-80-20") for m in ("mc-hrnet-am", "hrnet-w32", "mean-pose")),
    # ... and the same models (their dance-sim training side) on the real COCO and MPII images, beside the mean
    # pose of the same training side
    *((m, d, "keypoints2d", None, None, "dance-sim:random-80-20") for m in ("mc-hrnet-am", "hrnet-w32", "mean-pose")
      for d in ("coco", "mpii")),
    # paper 001's protocol: WAE and time-stepping pre-trained on AIST++-format dance, fine-tuned on the D-LSAM set
    *((m, "dlsam-sim", "fusion", "dlsam-1-2", None, "aistpp-sim") for m in LEARNED_FUSION),
)


def _cells(entries) -> tuple[Cell, ...]:
    return tuple(Cell(method=e[0], dataset=e[1], task=e[2], split=e[3], limit=e[4] if len(e) > 4 else None,
                      pretrain=e[5] if len(e) > 5 else None, preset=e[6] if len(e) > 6 else None)
                 for e in entries)


SUITES: dict[str, tuple[Cell, ...]] = {
    "default": (
        Cell(method="hold-last", dataset="aistpp", task="fusion"),
        Cell(method="ekf", dataset="aistpp", task="fusion"),
    ),
    "smoke": _cells(COVERAGE),
    "full": _cells(COVERAGE + FULL_ONLY),
}


def get_suite(name: str) -> tuple[Cell, ...]:
    if name not in SUITES:
        raise ConfigError(f"unknown suite {name!r} (suites: {', '.join(SUITES)})")
    return SUITES[name]
