"""Suites: declared lists of cells.

- ``default``: the fusion slice on the real AIST++ sample (what ``make demo`` runs).
- ``smoke``: every method on every dataset it applies to, on the small datasets; CI runs it and gates on it
  with ``bench regress`` (under 15 minutes on 2 cores).
- ``full``: the smoke cells plus the larger simulated sets; it builds the published leaderboards and, like
  every suite, resumes cell by cell (stored cells with a matching key are skipped).
"""

from __future__ import annotations

from bench.core.errors import ConfigError, did_you_mean
from bench.run.runner import Cell

__all__ = ["SUITES", "get_suite", "COVERAGE", "FULL_ONLY"]

FUSION = ("hold-last", "ekf", "ekf-ca")
LEARNED_FUSION = ("dlsam", "dlsam-m4", "dlsam-m4-keep", "dlspf")   # dlsam-m4-keep reuses dlsam-m4's training
ACTION_SKELETON = ("skeleton-cnn", "knn-dtw", "majority")
ANGLES = ("angles-raw", "angles-sparse", "angles-ekf")
ZOO_KEYPOINTS = ("mc-hrnet-am", "hrnet-w32")


# Every method on every dataset it applies to. A contract test checks that each registered method appears, so
# a new method cannot be left out of the tables by accident.
C = Cell
COVERAGE: tuple[Cell, ...] = (
    *(C(m, "aistpp", "fusion") for m in FUSION),                             # real AIST++: no training data
    *(C(m, "dlsam-sim", "fusion", "dlsam-1-2") for m in FUSION + LEARNED_FUSION),
    *(C(m, "cad60-sim", "action", "loso") for m in ACTION_SKELETON),
    *(C(m, "cad60-sim", "joint-angles", "loso") for m in ANGLES),
    C("pose-tracker", "posetrack18", "tracking", "val"),                     # real PoseTrack18 frames
    *(C("blazepose", d, "keypoints2d") for d in ("coco", "mpii", "posetrack18")),   # real images
    # the box-only floor of top-down keypoints: the mean pose of the real COCO sample's people, in each GT box
    *(C("mean-pose", d, "keypoints2d", pretrain="coco") for d in ("mpii", "posetrack18")),
    # zoo checkpoints (models/zoo), inference only: CI never trains
    C("mc-hrnet-am", "dance-sim", "keypoints2d", "random-80-20", preset="zoo"),
    C("detr-cmac", "dance-sim", "tracking", "random-80-20", preset="zoo"),
    # a streaming cell (bench run --stream): the EKF's outputs as they arrive 100 ms after each start
    C("ekf", "aistpp", "fusion", stream="fixed:100"),
)
# Larger sets for the published tables only (minutes each on 2 cores).
FULL_ONLY: tuple[Cell, ...] = (
    *(C(m, "kard-sim", "action", "loso") for m in ACTION_SKELETON),
    # paper 003's service-robot activities (Hello, Stop, Call, Pointing, Going, Coming, No Activity), and its
    # 75/25 protocol beside leave-one-subject-out on every skeleton set
    *(C(m, "service-sim", "action", "loso") for m in ACTION_SKELETON),
    # continuous takes of paper 002's commands between command-free stretches: the segmented instances here,
    # gesture spotting over the whole takes in `bench spotting`
    *(C(m, "gestures-stream-sim", "action", "loso") for m in ACTION_SKELETON),
    *(C(m, d, "action", "random-75-25") for d in ("cad60-sim", "kard-sim", "service-sim") for m in ACTION_SKELETON),
    *(C(m, d, "joint-angles", "loso") for d in ("gestures-sim", "kard-sim") for m in ANGLES),
    *(C(m, "dance-sim", "tracking", "random-80-20") for m in ("pose-tracker", "detr-cmac")),
    # the simple tracker on real per-frame poses (paper 000's baseline: BlazePose or MC-HRNet-AM, OKS + Hungarian)
    C("pose-tracker", "posetrack18", "tracking", "val", preset="blazepose"),
    *(C("pose-tracker", "dance-sim", "tracking", "random-80-20", preset=p) for p in ("blazepose", "mc_hrnet_am")),
    C("blazepose", "dance-sim", "keypoints2d", "random-80-20"),              # the learned models' 10 test videos
    # dense trajectories on the rendered elderly-gesture videos (paper 002 section 4)
    *(C(m, "gestures-sim", "action", "loso") for m in ("dt-bovw", "dt-vlad", "dt-fisher", "dt-bovw-bbox",
                                                       "dt-vlad-bbox", "dt-fisher-bbox")),
    # learned keypoint models: train on the simulated dance videos, test on held-out ones and on real images
    *(C(m, "dance-sim", "keypoints2d", "random-80-20") for m in ("mc-hrnet-am", "hrnet-w32", "mean-pose")),
    # ... and the same models (their dance-sim training side) on the real COCO and MPII images, beside the mean
    # pose of the same training side
    *(C(m, d, "keypoints2d", pretrain="dance-sim:random-80-20") for m in ("mc-hrnet-am", "hrnet-w32", "mean-pose")
      for d in ("coco", "mpii")),
    # the model zoo (models/zoo, `bench train`): the same networks trained far longer, loaded without training, on
    # the dance-sim test videos and on the real COCO, MPII and PoseTrack18 samples; detr-cmac and the simple
    # tracker on the zoo MC-HRNet-AM's poses
    C("hrnet-w32", "dance-sim", "keypoints2d", "random-80-20", preset="zoo"),
    *(C(m, d, "keypoints2d", preset="zoo", pretrain="dance-sim:random-80-20") for m in ZOO_KEYPOINTS
      for d in ("coco", "mpii", "posetrack18")),
    C("pose-tracker", "dance-sim", "tracking", "random-80-20", preset="zoo"),
    # paper 001's protocol: WAE and time-stepping pre-trained on AIST++-format dance, fine-tuned on the D-LSAM set
    *(C(m, "dlsam-sim", "fusion", "dlsam-1-2", pretrain="aistpp-sim") for m in LEARNED_FUSION),
    # streaming cells at each method's own measured step time: the zoo keypoint models, the filters on real
    # AIST++, the simple tracker on the zoo poses (re-run on the frames it would have started on)
    *(C(m, "dance-sim", "keypoints2d", "random-80-20", preset="zoo", stream="measured") for m in ZOO_KEYPOINTS),
    *(C(m, "aistpp", "fusion", stream="measured") for m in FUSION),
    C("pose-tracker", "dance-sim", "tracking", "random-80-20", preset="zoo", stream="measured"),
)
del C

SUITES: dict[str, tuple[Cell, ...]] = {
    "default": (
        Cell(method="hold-last", dataset="aistpp", task="fusion"),
        Cell(method="ekf", dataset="aistpp", task="fusion"),
    ),
    "smoke": COVERAGE,
    "full": COVERAGE + FULL_ONLY,
}


def get_suite(name: str) -> tuple[Cell, ...]:
    if name not in SUITES:
        raise ConfigError(f"unknown suite {name!r}{did_you_mean(name, SUITES)} (suites: {', '.join(SUITES)})")
    return SUITES[name]
