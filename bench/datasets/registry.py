"""The dataset registry: every adapter's name, import target and one-line description. Listing imports nothing heavy."""

from __future__ import annotations

from bench.core.registry import Registry

__all__ = ["datasets"]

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
    # simulated copies in each dataset's real format, generated on first use (bench.sim)
    "kard-sim": ("bench.sim.registered:KARDSim", "simulated KARD files (10 subjects x 3, Kinect noise)"),
    "cad60-sim": ("bench.sim.registered:CAD60Sim", "simulated CAD-60 files (4 persons x 2, Kinect noise)"),
    "gestures-sim": ("bench.sim.registered:GesturesSim",
                     "simulated elderly gestures: rendered video, mocap joints and angles (6 subjects x 2)"),
    "gestures-stream-sim": ("bench.sim.registered:GestureStreamsSim",
                            "simulated continuous gesture takes: 8 commands between command-free stretches, "
                            "mocap (6 subjects x 3 takes; gesture spotting)"),
    "dance-sim": ("bench.sim.registered:DanceSim",
                  "simulated dance videos, slow and fast, exact 2D keypoints (4 dancers)"),
    "dlsam-sim": ("bench.sim.registered:DLSAMSim",
                  "simulated D-LSAM release: truth, headset upper body, phone full body (daily/dance/sport)"),
    "aistpp-sim": ("bench.sim.registered:AISTPPSim", "simulated AIST++-format dance motion, 60 fps"),
    "service-sim": ("bench.sim.registered:ServiceSim",
                    "simulated service-robot set in CAD-60 files (4 persons x 3 x 7 classes, Kinect noise)"),
})
