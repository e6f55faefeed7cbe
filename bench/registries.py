"""The three registries and their lazy built-ins. Listing them imports no heavy dependency."""

from __future__ import annotations

from bench.registry import Registry

__all__ = ["datasets", "baselines", "metrics"]

datasets: Registry = Registry("dataset", {
    "aistpp": ("bench.datasets.aistpp:AISTPP", "AIST++ dance 3D keypoints (real sample: 1 sequence, 60 fps)"),
    "coco": ("bench.datasets.coco:COCOKeypoints",
             "COCO person keypoints, one episode per image (real sample: 4 images, 14 persons)"),
    "mpii": ("bench.datasets.mpii:MPII",
             "MPII Human Pose, HRNet/mmpose JSON, one episode per image (real sample: 5 persons; no head boxes)"),
    "posetrack18": ("bench.datasets.posetrack18:PoseTrack18",
                    "PoseTrack18 pose tracking, one episode per video (real sample: 3 labelled frames + 5-frame clip)"),
    "cad60": ("bench.datasets.cad60:CAD60Dataset",
              "CAD-60 Kinect skeletons, 12 activities + still/random (real label sample: 68 sequences, no joints)"),
    "service": ("bench.datasets.service:ServiceRobot",
                "paper 003's service-robot set: 6 interactions + No Activity, 4 persons (unpublished; CAD-60 format)"),
    "kard": ("bench.datasets.kard:KARD", "KARD Kinect skeletons of 18 activities (15 joints, 30 fps nominal)"),
    "gestures": ("bench.datasets.gestures:Gestures", "elderly gesture commands of paper 002 (the project's own format)"),
    "dance": ("bench.datasets.dance:Dance", "dance videos in paper 000's set format: COCO-17 2D, track ids, tempo, moves"),
    "dlsam": ("bench.datasets.dlsam:DLSAM",
              "D-LSAM release: Quest 3 upper body + smartphone full body + multi-camera truth (Unity-18, 60 Hz)"),
    "mcap": ("bench.datasets.mcap_skeleton:MCAPSkeleton",
             "a folder of MCAP recordings of skeleton topics (ground truth, streams, predictions)"),
    # simulated copies in each dataset's real format, generated on first use (bench.datasets.synthetic)
    "kard-sim": ("bench.datasets.synthetic.registered:KARDSim", "simulated KARD files (10 subjects x 3, Kinect noise)"),
    "cad60-sim": ("bench.datasets.synthetic.registered:CAD60Sim", "simulated CAD-60 files (4 persons x 2, Kinect noise)"),
    "gestures-sim": ("bench.datasets.synthetic.registered:GesturesSim",
                     "simulated elderly gestures: rendered video, mocap joints and angles (6 subjects x 2)"),
    "dance-sim": ("bench.datasets.synthetic.registered:DanceSim",
                  "simulated dance videos, slow and fast, exact 2D keypoints (4 dancers)"),
    "dlsam-sim": ("bench.datasets.synthetic.registered:DLSAMSim",
                  "simulated D-LSAM release: truth, headset upper body, phone full body (daily/dance/sport)"),
    "aistpp-sim": ("bench.datasets.synthetic.registered:AISTPPSim", "simulated AIST++-format dance motion, 60 fps"),
    "service-sim": ("bench.datasets.synthetic.registered:ServiceSim",
                    "simulated service-robot set in CAD-60 files (4 persons x 3 x 7 classes, Kinect noise)"),
})

baselines: Registry = Registry("method", {
    "hold-last": ("bench.baselines.hold_last:HoldLast",
                  "fusion reference: real-time upper body, rest held from the last delayed frame"),
    "ekf": ("bench.baselines.ekf:EKF", "constant-velocity Kalman filter per joint fusing both streams (paper 001)"),
    "ekf-ca": ("bench.baselines.ekf_ca:EKFCA", "constant-acceleration Kalman filter per joint fusing both streams"),
    "dlsam": ("bench.baselines.dlsam.method:DLSAM",
              "D-LSAM initial design: WAE + variational time-stepping + gated cross-attention (paper 001)"),
    "dlsam-m4": ("bench.baselines.dlsam.method:DLSAMM4",
                 "D-LSAM Method 4: observation-based batch correction of the delay window (paper 001, 5.2.4)"),
    "dlspf": ("bench.baselines.dlsam.method:DLSPF",
              "D-LSPF: particle filter in the WAE latent with soft resampling (paper 001 baseline)"),
    "blazepose": ("bench.baselines.blazepose:BlazePose",
                  "MediaPipe BlazePose (full): real pretrained reference, top-down in GT boxes, bundled model"),
    "mc-hrnet-am": ("bench.baselines.hrnet.method:MCHRNetAMMethod",
                    "paper 000's MC-HRNet-AM (multi-dimensional convolution + coordinate attention), top-down heatmaps"),
    "hrnet-w32": ("bench.baselines.hrnet.method:HRNetW32Method", "HRNet-W32 reference (Sun et al. 2019), top-down heatmaps"),
    "detr-cmac": ("bench.baselines.detr_cmac:DETRCMAC",
                  "paper 000 improved DETR (hourglass, cross-scale encoder, deformable decoder) + CMAC curve tracking"),
    "pose-tracker": ("bench.baselines.pose_tracker:PoseTracker",
                     "simple tracker: per-frame poses (default oracle-noisy GT) linked by OKS + Hungarian"),
    "skeleton-cnn": ("bench.baselines.skeleton_cnn:SkeletonCNN",
                     "paper 003: 17-layer CNN on the 5 most informative joints (Gaussian entropy)"),
    "knn-dtw": ("bench.baselines.action_refs:KnnDTW",
                "action reference: 1-NN under DTW on torso-relative, height-normalised sequences"),
    "majority": ("bench.baselines.action_refs:Majority", "action reference: the training fold's most frequent class"),
    "dt-bovw": ("bench.baselines.dense_traj.method:DTBoVW",
                "dense trajectories + BoVW + multichannel chi2 SVM (paper 002, section 4)"),
    "dt-vlad": ("bench.baselines.dense_traj.method:DTVLAD", "dense trajectories + VLAD + linear SVM (paper 002)"),
    "dt-fisher": ("bench.baselines.dense_traj.method:DTFisher",
                  "dense trajectories + PCA/2 Fisher vectors + linear SVM (paper 002)"),
    "dt-bovw-bbox": ("bench.baselines.dense_traj.method:DTBoVWBox", "dt-bovw with the subject-box filter (Table 4)"),
    "dt-vlad-bbox": ("bench.baselines.dense_traj.method:DTVLADBox", "dt-vlad with the subject-box filter"),
    "dt-fisher-bbox": ("bench.baselines.dense_traj.method:DTFisherBox", "dt-fisher with the subject-box filter"),
    "angles-raw": ("bench.baselines.joint_angles:AnglesRaw",
                   "hip/knee angles straight from the noisy 3D joints; confidence = min of the three (paper 002)"),
    "angles-sparse": ("bench.baselines.joint_angles:AnglesSparse",
                      "sparse-coding denoising, dictionary from ground-truth angles, K=200, l1=10, l2=0.001 (paper 002)"),
    "angles-ekf": ("bench.baselines.joint_angles:AnglesEKF",
                   "constant-velocity Kalman filter + RTS smoother on the angle trajectories, noise fitted per fold"),
})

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
