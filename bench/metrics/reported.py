"""The metrics the tasks report that are not one function's output: each named once, with its one description.

A task declares its metrics by registry name (:data:`bench.tasks.TASKS`); the registry
(:mod:`bench.metrics.registry`) holds these beside the function metrics of the other modules (``oks_ap``,
``accuracy``, ``angle_rmse``, ... are both: one function computes exactly what the task reports).
"""

from __future__ import annotations

from bench.metrics.base import Metric

__all__ = ["REPORTED"]

REPORTED: tuple[Metric, ...] = (
    # keypoints2d
    Metric("poseval_ap", "higher", "%", "PoseTrack's own AP (poseval evaluateAP): per joint, detections matched "
           "at PCKh 0.5 (<=, head boxes), VOC AP; mean over poseval's 15 joints"),
    Metric("pckh@0.5", "higher", "%", "PCKh at 0.5 head size (head boxes: PoseTrack's, MPII's official; the "
           "calibrated head_top-upper_neck substitute where a set has none), strict <, count-weighted"),
    Metric("kp_accuracy", "higher", "fraction", "keypoint accuracy: correct / emitted labelled keypoints, "
           "correct = within 0.05 x GT box longer side"),
    Metric("kp_recall", "higher", "fraction", "keypoint recall: correct / labelled keypoints (PCK@0.05 box)"),
    Metric("kp_f", "higher", "fraction", "harmonic mean of kp_accuracy and kp_recall"),
    Metric("oks_ap_blur_drop", "lower", "fraction", "oks_ap on clean frames minus oks_ap on motion-blurred frames"),
    Metric("oks_ap_occlusion_drop", "lower", "fraction", "oks_ap on clean frames minus oks_ap with occluding patches"),
    Metric("pckh_blur_drop", "lower", "%", "pckh@0.5 on clean frames minus on motion-blurred frames (points)"),
    Metric("pckh_occlusion_drop", "lower", "%", "pckh@0.5 on clean frames minus with occluding patches (points)"),
    # tracking
    Metric("mota_joint", "higher", "%", "per-joint MOTA at PCKh 0.5, mean over joints (PoseTrack poseval)"),
    Metric("mota", "higher", "%", "CLEAR MOTA on persons, keypoint-extent boxes, IoU >= 0.5 (TrackEval)"),
    Metric("idf1", "higher", "%", "IDF1 on persons, keypoint-extent boxes, IoU >= 0.5 (TrackEval)"),
    Metric("hota", "higher", "%", "HOTA on persons, keypoint-extent boxes, mean over alpha 0.05..0.95 (TrackEval)"),
    Metric("deta", "higher", "%", "HOTA's detection accuracy DetA, mean over alpha"),
    Metric("assa", "higher", "%", "HOTA's association accuracy AssA, mean over alpha"),
    Metric("pose_hota", "higher", "%", "keypoint HOTA as PoseTrack21 scores pose tracking: per joint, similarity "
           "max(0, 1 - d / 0.5 head size), mean over joints and alpha 0.05..0.95"),
    Metric("pose_deta", "higher", "%", "keypoint HOTA's detection accuracy DetA (PoseTrack21), mean over joints, alpha"),
    Metric("pose_assa", "higher", "%", "keypoint HOTA's association accuracy AssA (PoseTrack21), mean over joints, "
           "alpha"),
    *(Metric(f"track_acc_{m}", "higher", "%", f"paper 000 tracking accuracy on {m.replace('_', ' ')} frames: GT "
             f"joints matched at PCKh 0.5 without an id switch") for m in ("jump", "spin", "thomas_total_spin")),
    Metric("curve_fit_rate", "higher", "%", "share of GT-track frames within 5% of the pose curve's amplitude"),
    Metric("curve_fit_rate_dtw", "higher", "%", "pose-curve fit rate after DTW alignment"),
    Metric("curve_dtw", "lower", "% amplitude", "DTW distance per warping step / pose-curve amplitude"),
    # fusion
    *(Metric(f"{name}@{ms}", "lower", "m", f"{what}, {ms} delay")
      for name, what in (("mpjpe", "MPJPE, root-relative (paper 001's protocol), all joints"),
                         ("mpjpe_abs", "MPJPE, absolute (world frame), all joints"),
                         ("mpjpe_unseen", "MPJPE, absolute, joints the real-time stream does not see"))
      for ms in ("100ms", "400ms")),
    # joint-angles
    *(Metric(f"angle_rmse_{n}", "lower", "deg", f"RMSE of the {n.replace('_', ' ')} angle over detected frames "
             "(confidence >= eps 0.2)") for n in ("left_hip", "right_hip", "left_knee", "right_knee")),
)
