"""The metric registry: every metric's name, import target and one-line description."""

from __future__ import annotations

from bench.core.registry import Registry

__all__ = ["metrics"]

metrics: Registry = Registry("metric", {
    # 3D pose (m)
    "mpjpe": ("bench.metrics.pose3d:MPJPE", "mean per-joint position error (m), VideoPose3D protocol #1"),
    "pa_mpjpe": ("bench.metrics.pose3d:PA_MPJPE", "MPJPE after per-sample similarity Procrustes (m)"),
    "n_mpjpe": ("bench.metrics.pose3d:N_MPJPE", "MPJPE after per-sample least-squares scale (m)"),
    "mpjve": ("bench.metrics.pose3d:MPJVE", "mean per-joint velocity error (m/frame; m/s with fps)"),
    # 2D keypoints: the ten COCO numbers (pycocotools 2.0.11 parity), then PCK
    **{f"oks_{n}": (f"bench.metrics.coco:OKS_{n.upper()}", d) for n, d in (
        ("ap", "COCO keypoint AP, OKS 0.50:0.95, maxDets 20"), ("ap50", "COCO keypoint AP at OKS 0.50"),
        ("ap75", "COCO keypoint AP at OKS 0.75"), ("apm", "COCO keypoint AP, medium persons"),
        ("apl", "COCO keypoint AP, large persons"), ("ar", "COCO keypoint AR, OKS 0.50:0.95, maxDets 20"),
        ("ar50", "COCO keypoint AR at OKS 0.50"), ("ar75", "COCO keypoint AR at OKS 0.75"),
        ("arm", "COCO keypoint AR, medium persons"), ("arl", "COCO keypoint AR, large persons"))},
    "pckh": ("bench.metrics.pck:PCKH", "MPII PCKh@0.5, joint-count weighted, pelvis/thorax masked, strict < (%)"),
    "pck": ("bench.metrics.pck:PCK", "PCK with a bbox or torso normaliser, uniform mean over joints"),
    # joint angles
    "angle_rmse": ("bench.metrics.angles:ANGLE_RMSE", "mean over hip/knee angles of RMSE on detected frames (deg)"),
    "angle_detection_rate": ("bench.metrics.angles:ANGLE_DETECTION_RATE",
                             "fraction of frames whose three joints all have confidence >= epsilon"),
    # classification
    "accuracy": ("bench.metrics.classification:ACCURACY", "fraction of correctly labelled samples"),
    "mean_class_accuracy": ("bench.metrics.classification:MEAN_CLASS_ACCURACY",
                            "mean per-class recall; classes without test samples count 0 (MMAction2)"),
    "macro_f1": ("bench.metrics.classification:MACRO_F1", "unweighted mean of per-class F1"),
    "top5_accuracy": ("bench.metrics.classification:TOP5_ACCURACY", "true class among the 5 highest scores"),
    # tracking
    "mota": ("bench.metrics.tracking:MOTA", "CLEAR MOTA on persons (TrackEval clear.py)"),
    "motp": ("bench.metrics.tracking:MOTP", "CLEAR MOTP: mean similarity of matched pairs (TrackEval)"),
    "idf1": ("bench.metrics.tracking:IDF1", "identity F1 of globally matched trajectories (TrackEval identity.py)"),
    "pose_mota": ("bench.metrics.tracking:POSE_MOTA", "PoseTrack per-joint MOTA at PCKh 0.5, mean over joints (%)"),
    "action_tracking_accuracy": ("bench.metrics.curves:ACTION_TRACKING_ACCURACY",
                                 "per-action fraction of GT joint-frames tracked correctly (paper 000)"),
    "pose_curve_fit_rate": ("bench.metrics.curves:POSE_CURVE_FIT_RATE",
                            "fraction of frames within 5% of the reference pose curve's amplitude (paper 000)"),
    "dtw": ("bench.metrics.curves:DTW", "dynamic time warping distance between two pose sequences"),
    "dtw_normalised": ("bench.metrics.curves:NORMALISED_DTW", "DTW distance divided by the warping-path length"),
})
