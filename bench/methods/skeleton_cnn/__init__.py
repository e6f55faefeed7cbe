"""skeleton-cnn (paper 003): pre-processing and joint selection (numpy), the 17-layer CNN (torch, lazy)."""

from bench.methods.skeleton_cnn.method import SkeletonCNN, SkeletonCNNConfig

__all__ = ["SkeletonCNN", "SkeletonCNNConfig"]
