"""The five tasks: what a method reads, what is scored, which metrics (primary first) and the default split.

A task implementation turns loaded episodes into the episodes a method sees (``prepare``) and scores the
method's predictions against them (``score``). Only the task decides which metric functions to call.
"""

from __future__ import annotations

import importlib

from bench.core.errors import ConfigError
from bench.core.types import MetricSpec, Task
from bench.tasks.base import TaskBase

__all__ = ["TASKS", "get_task", "task_impl"]


def _spec(name: str, direction: str, unit: str, description: str) -> MetricSpec:
    return MetricSpec(name, direction, unit, description)  # type: ignore[arg-type]


TASKS: dict[str, Task] = {
    "keypoints2d": Task(
        "keypoints2d", "2D keypoints of every person in an image (top-down, ground-truth person boxes)",
        inputs=("frames", "boxes"), targets=("joints2d",), prediction=("joints2d", "scores"),
        metrics=(
            *(_spec(f"oks_{f.lower()}", "higher", "fraction", f"COCO keypoint {what}, maxDets 20 (pycocotools 2.0.11 "
                    "parity), GT person boxes") for f, what in (
                ("AP", "AP, OKS 0.50:0.95"), ("AP50", "AP at OKS 0.50"), ("AP75", "AP at OKS 0.75"),
                ("APm", "AP, medium persons (32²-96² px²)"), ("APl", "AP, large persons (> 96² px²)"),
                ("AR", "AR, OKS 0.50:0.95"), ("AR50", "AR at OKS 0.50"), ("AR75", "AR at OKS 0.75"),
                ("ARm", "AR, medium persons"), ("ARl", "AR, large persons"))),
            _spec("pckh@0.5", "higher", "%", "PCKh at 0.5 head size (PoseTrack head boxes; MPII head_top-upper_neck "
                  "substitute), strict <, count-weighted"),
            _spec("kp_accuracy", "higher", "fraction", "keypoint accuracy: correct / emitted labelled keypoints, "
                  "correct = within 0.05 x GT box longer side"),
            _spec("kp_recall", "higher", "fraction", "keypoint recall: correct / labelled keypoints (PCK@0.05 box)"),
            _spec("kp_f", "higher", "fraction", "harmonic mean of kp_accuracy and kp_recall"),
            _spec("oks_ap_blur_drop", "lower", "fraction", "oks_ap on clean frames minus oks_ap on motion-blurred frames"),
            _spec("oks_ap_occlusion_drop", "lower", "fraction", "oks_ap on clean frames minus oks_ap with occluding patches"),
            _spec("pckh_blur_drop", "lower", "%", "pckh@0.5 on clean frames minus on motion-blurred frames (points)"),
            _spec("pckh_occlusion_drop", "lower", "%", "pckh@0.5 on clean frames minus with occluding patches (points)")),
        primary="oks_ap", default_split="test"),
    "tracking": Task(
        "tracking", "per-frame poses with track ids, and action segments",
        inputs=("frames",), targets=("joints2d", "track_ids"), prediction=("joints2d", "track_ids"),
        metrics=(
            _spec("mota_joint", "higher", "%", "per-joint MOTA at PCKh 0.5, mean over joints (PoseTrack poseval)"),
            _spec("mota", "higher", "%", "CLEAR MOTA on persons, keypoint-extent boxes, IoU >= 0.5 (TrackEval)"),
            _spec("idf1", "higher", "%", "IDF1 on persons, keypoint-extent boxes, IoU >= 0.5 (TrackEval)"),
            _spec("hota", "higher", "%", "HOTA on persons, keypoint-extent boxes, mean over alpha 0.05..0.95 (TrackEval)"),
            _spec("deta", "higher", "%", "HOTA's detection accuracy DetA, mean over alpha"),
            _spec("assa", "higher", "%", "HOTA's association accuracy AssA, mean over alpha"),
            *(_spec(f"track_acc_{m}", "higher", "%",
                    f"paper 000 tracking accuracy on {m.replace('_', ' ')} frames: GT joints matched at PCKh 0.5 "
                    f"without an id switch") for m in ("jump", "spin", "thomas_total_spin")),
            _spec("curve_fit_rate", "higher", "%", "share of GT-track frames within 5% of the pose curve's amplitude"),
            _spec("curve_fit_rate_dtw", "higher", "%", "pose-curve fit rate after DTW alignment"),
            _spec("curve_dtw", "lower", "% amplitude", "DTW distance per warping step / pose-curve amplitude")),
        primary="mota_joint", default_split="test"),
    "fusion": Task(
        "fusion", "full-body 3D now, from a real-time upper-body stream and a delayed full-body stream",
        inputs=("streams",), targets=("joints3d",), prediction=("joints3d",),
        metrics=tuple(
            _spec(f"{name}@{ms}", "lower", "m", f"{what}, {ms} delay")
            for name, what in (("mpjpe", "MPJPE, root-relative (paper 001's protocol), all joints"),
                               ("mpjpe_abs", "MPJPE, absolute (world frame), all joints"),
                               ("mpjpe_unseen", "MPJPE, absolute, joints the real-time stream does not see"))
            for ms in ("100ms", "400ms")),
        primary="mpjpe@100ms", default_split="all"),
    "joint-angles": Task(
        "joint-angles", "hip and knee angles from a noisy RGB-D skeleton with confidences",
        inputs=("joints3d", "confidence"), targets=("angles",), prediction=("angles", "angle_confidence"),
        metrics=(_spec("angle_rmse", "lower", "deg",
                       "mean over the 4 hip/knee angles of the RMSE over detected frames (confidence >= eps 0.2)"),
                 *(_spec(f"angle_rmse_{n}", "lower", "deg",
                         f"RMSE of the {n.replace('_', ' ')} angle over detected frames (confidence >= eps 0.2)")
                   for n in ("left_hip", "right_hip", "left_knee", "right_knee")),
                 _spec("angle_detection_rate", "higher", "fraction",
                       "fraction of frames in which an angle is detected (confidence >= eps 0.2), mean over the 4 angles")),
        primary="angle_rmse", default_split="loso"),
    "action": Task(
        "action", "class label of a skeleton sequence or video",
        inputs=("joints3d", "frames"), targets=("labels",), prediction=("label",),
        metrics=(_spec("accuracy", "higher", "fraction", "top-1 accuracy"),
                 _spec("mean_class_accuracy", "higher", "fraction",
                       "mean per-class recall; a class with no test sample counts 0 (MMAction2)"),
                 _spec("macro_f1", "higher", "fraction", "unweighted mean of per-class F1")),
        primary="accuracy", default_split="loso"),
}


def get_task(name: str) -> Task:
    if name not in TASKS:
        import difflib
        close = difflib.get_close_matches(name, list(TASKS), n=2, cutoff=0.5)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ConfigError(f"unknown task {name!r}{hint} (tasks: {', '.join(TASKS)})")
    return TASKS[name]




# Implementations, imported on first use: "task name" -> "module:Class".
_IMPLS = {"fusion": "bench.tasks.fusion:FusionTask", "action": "bench.tasks.action:ActionTask",
          "joint-angles": "bench.tasks.joint_angles:JointAnglesTask", "tracking": "bench.tasks.tracking:TrackingTask",
          "keypoints2d": "bench.tasks.keypoints2d:Keypoints2DTask"}


def task_impl(name: str) -> TaskBase:
    spec = get_task(name)
    if name not in _IMPLS:
        raise ConfigError(f"task {name!r} is declared but not runnable yet (runnable: {', '.join(_IMPLS)})")
    module, _, attr = _IMPLS[spec.name].partition(":")
    return getattr(importlib.import_module(module), attr)()
