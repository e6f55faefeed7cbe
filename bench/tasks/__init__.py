"""The five tasks: what a method reads, what is scored, which metrics (primary first) and the default split.

A task implementation turns loaded episodes into the episodes a method sees (``prepare``) and scores the
method's predictions against them (``score``). Only the task decides which metric functions to call.
"""

from __future__ import annotations

import importlib

from bench.core.errors import ConfigError, did_you_mean
from bench.core.types import Task
from bench.metrics.registry import metric_specs
from bench.tasks.base import TaskBase

__all__ = ["TASKS", "get_task", "task_impl"]

# Each task names its metrics in the metric registry, which holds their one description, direction and unit.
TASKS: dict[str, Task] = {
    "keypoints2d": Task(
        "keypoints2d", "2D keypoints of every person in an image (top-down, ground-truth person boxes)",
        inputs=("frames", "boxes"), targets=("joints2d",), prediction=("joints2d", "scores"),
        metrics=metric_specs(
            "oks_ap", "poseval_ap",
            *(f"oks_{f}" for f in ("ap50", "ap75", "apm", "apl", "ar", "ar50", "ar75", "arm", "arl")),
            "pckh@0.5", "kp_accuracy", "kp_recall", "kp_f", "oks_ap_blur_drop", "oks_ap_occlusion_drop",
            "pckh_blur_drop", "pckh_occlusion_drop"),
        primary="oks_ap", default_split="test"),
    "tracking": Task(
        "tracking", "per-frame poses with track ids, and action segments",
        inputs=("frames",), targets=("joints2d", "track_ids"), prediction=("joints2d", "track_ids"),
        metrics=metric_specs("mota_joint", "mota", "idf1", "hota", "deta", "assa", "pose_hota", "pose_deta",
                             "pose_assa", "track_acc_jump",
                             "track_acc_spin", "track_acc_thomas_total_spin", "curve_fit_rate", "curve_fit_rate_dtw",
                             "curve_dtw"),
        primary="mota_joint", default_split="test"),
    "fusion": Task(
        "fusion", "full-body 3D now, from a real-time upper-body stream and a delayed full-body stream",
        inputs=("streams",), targets=("joints3d",), prediction=("joints3d",),
        metrics=metric_specs(*(f"{name}@{ms}" for name in ("mpjpe", "mpjpe_abs", "mpjpe_unseen")
                               for ms in ("100ms", "400ms"))),
        primary="mpjpe@100ms", default_split="all"),
    "joint-angles": Task(
        "joint-angles", "hip and knee angles from a noisy RGB-D skeleton with confidences",
        inputs=("joints3d", "confidence"), targets=("angles",), prediction=("angles", "angle_confidence"),
        metrics=metric_specs("angle_rmse", *(f"angle_rmse_{n}" for n in ("left_hip", "right_hip", "left_knee",
                                                                         "right_knee")), "angle_detection_rate"),
        primary="angle_rmse", default_split="loso"),
    "action": Task(
        "action", "class label of a skeleton sequence or video",
        inputs=("joints3d", "frames"), targets=("labels",), prediction=("label",),
        metrics=metric_specs("accuracy", "mean_class_accuracy", "macro_f1"),
        primary="accuracy", default_split="loso"),
}


def get_task(name: str) -> Task:
    if name not in TASKS:
        raise ConfigError(f"unknown task {name!r}{did_you_mean(name, TASKS)} (tasks: {', '.join(TASKS)})")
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
