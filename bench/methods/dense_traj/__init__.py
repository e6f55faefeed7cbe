"""Dense trajectories for gesture recognition (paper 002 section 4): tracking, descriptors, BoVW / VLAD /
Fisher encodings, chi2 multichannel and linear one-vs-all SVMs, background filtering and the on-line mode.

Importing this package needs numpy only; OpenCV is imported when frames are processed.
"""

from bench.methods.dense_traj.method import (DenseTrajConfig, DenseTrajectories, DTBoVW, DTBoVWBox, DTFisher,
                                               DTFisherBox, DTVLAD, DTVLADBox, video_features)

__all__ = ["DenseTrajConfig", "DenseTrajectories", "DTBoVW", "DTBoVWBox", "DTFisher", "DTFisherBox", "DTVLAD",
           "DTVLADBox", "video_features"]
