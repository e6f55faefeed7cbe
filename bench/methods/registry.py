"""The method registry: every method's name, import target and one-line description. Listing imports nothing heavy."""

from __future__ import annotations

from bench.core.registry import Registry

__all__ = ["methods"]

methods: Registry = Registry("method", {
    "hold-last": ("bench.methods.hold_last:HoldLast",
                  "fusion reference: real-time upper body, rest held from the last delayed frame"),
    "ekf": ("bench.methods.ekf:EKF", "constant-velocity Kalman filter per joint fusing both streams (paper 001)"),
    "ekf-ca": ("bench.methods.ekf_ca:EKFCA", "constant-acceleration Kalman filter per joint fusing both streams"),
    "dlsam": ("bench.methods.dlsam.method:DLSAM",
              "D-LSAM initial design: WAE + variational time-stepping + gated cross-attention (paper 001)"),
    "dlsam-m4": ("bench.methods.dlsam.method:DLSAMM4",
                 "D-LSAM Method 4: observation-based batch correction of the delay window (paper 001, 5.2.4)"),
    "dlsam-m4-keep": ("bench.methods.dlsam.method:DLSAMM4Keep",
                      "Method 4's trained network with the headset's measured joints passed through (not the paper's)"),
    "dlspf": ("bench.methods.dlsam.method:DLSPF",
              "D-LSPF: particle filter in the WAE latent with soft resampling (paper 001 baseline)"),
    "blazepose": ("bench.methods.blazepose:BlazePose",
                  "MediaPipe BlazePose (full): real pretrained reference, top-down in GT boxes, bundled model"),
    "mc-hrnet-am": ("bench.methods.hrnet.method:MCHRNetAMMethod",
                    "paper 000's MC-HRNet-AM (multi-dimensional convolution + coordinate attention), top-down heatmaps"),
    "hrnet-w32": ("bench.methods.hrnet.method:HRNetW32Method", "HRNet-W32 reference (Sun et al. 2019), top-down heatmaps"),
    "mean-pose": ("bench.methods.mean_pose:MeanPose",
                  "keypoints2d reference: each joint at its training mean position relative to the GT box"),
    "detr-cmac": ("bench.methods.detr_cmac:DETRCMAC",
                  "paper 000 improved DETR (hourglass, cross-scale encoder, deformable decoder) + CMAC curve tracking"),
    "pose-tracker": ("bench.methods.pose_tracker:PoseTracker",
                     "simple tracker: per-frame poses (default oracle-noisy GT) linked by OKS + Hungarian"),
    "skeleton-cnn": ("bench.methods.skeleton_cnn:SkeletonCNN",
                     "paper 003: 17-layer CNN on the 5 most informative joints (Gaussian entropy)"),
    "knn-dtw": ("bench.methods.action_refs:KnnDTW",
                "action reference: 1-NN under DTW on torso-relative, height-normalised sequences"),
    "majority": ("bench.methods.action_refs:Majority", "action reference: the training fold's most frequent class"),
    "dt-bovw": ("bench.methods.dense_traj.method:DTBoVW",
                "dense trajectories + BoVW + multichannel chi2 SVM (paper 002, section 4)"),
    "dt-vlad": ("bench.methods.dense_traj.method:DTVLAD", "dense trajectories + VLAD + linear SVM (paper 002)"),
    "dt-fisher": ("bench.methods.dense_traj.method:DTFisher",
                  "dense trajectories + PCA/2 Fisher vectors + linear SVM (paper 002)"),
    "dt-bovw-bbox": ("bench.methods.dense_traj.method:DTBoVWBox", "dt-bovw with the subject-box filter (Table 4)"),
    "dt-vlad-bbox": ("bench.methods.dense_traj.method:DTVLADBox", "dt-vlad with the subject-box filter"),
    "dt-fisher-bbox": ("bench.methods.dense_traj.method:DTFisherBox", "dt-fisher with the subject-box filter"),
    "angles-raw": ("bench.methods.joint_angles:AnglesRaw",
                   "hip/knee angles straight from the noisy 3D joints; confidence = min of the three (paper 002)"),
    "angles-sparse": ("bench.methods.joint_angles:AnglesSparse",
                      "sparse-coding denoising, dictionary from ground-truth angles, K=200, l1=10, l2=0.001 (paper 002)"),
    "angles-ekf": ("bench.methods.joint_angles:AnglesEKF",
                   "constant-velocity Kalman filter + RTS smoother on the angle trajectories, noise fitted per fold"),
})
