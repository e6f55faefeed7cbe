"""Kernels and the one-vs-all SVM of paper 002 section 4. numpy only.

- :func:`chi2_distance`: ``D(h, g) = 1/2 sum_k (h_k - g_k)^2 / (h_k + g_k)`` (0/0 = 0), the chi2 distance of
  Wang et al. 2011 / Laptev et al. 2008 between BoVW histograms.
- :func:`multichannel_kernel`: Eq. 5, ``K(h_i, h_j) = exp(-sum_c D(h_i^c, h_j^c) / A_c)`` with ``A_c`` the mean
  chi2 distance between all pairs of training videos of channel c (a one-channel Eq. 5 is the chi2 kernel).
- :class:`OneVsAllSVM`: one binary SVM per class on a precomputed kernel, "select the class with the highest
  score" (section 4). Each is the L1-loss (hinge) soft-margin SVM solved in the dual by coordinate descent
  (Hsieh et al., ICML 2008, the liblinear solver, here on a precomputed kernel); the bias is learned as a
  weight on a constant feature (liblinear's convention), i.e. the kernel ``K + 1``. Linear SVMs (VLAD, Fisher)
  use the kernel ``X X^T``, which is exact for a linear model and cheap when videos are few.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bench.core.errors import MethodError

__all__ = ["chi2_distance", "channel_means", "multichannel_kernel", "linear_kernel", "OneVsAllSVM", "svm_dual_cd"]


def chi2_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Chi2 distances (N, M) between non-negative histograms a (N, K) and b (M, K)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise MethodError(f"expected histograms (N, K) and (M, K), got {a.shape} and {b.shape}")
    out = np.empty((len(a), len(b)))
    for i in range(len(a)):                     # row by row: memory M x K instead of N x M x K
        s = a[i][None, :] + b
        d = (a[i][None, :] - b) ** 2
        out[i] = 0.5 * np.where(s > 0, d / np.where(s > 0, s, 1.0), 0.0).sum(1)
    return out


def channel_means(train: Sequence[np.ndarray]) -> np.ndarray:
    """A_c (C,): mean chi2 distance between all pairs (i != j) of training histograms of each channel."""
    out = []
    for h in train:
        n = len(h)
        d = chi2_distance(h, h)
        a = d.sum() / (n * (n - 1)) if n > 1 else 0.0
        out.append(a if a > 0 else 1.0)         # identical training histograms: any scale gives K = 1
    return np.asarray(out)


def multichannel_kernel(a: Sequence[np.ndarray], b: Sequence[np.ndarray], means: np.ndarray) -> np.ndarray:
    """Eq. 5 between videos a (channels of (N, K_c)) and b (channels of (M, K_c)): (N, M) in (0, 1]."""
    if len(a) != len(b) or len(a) != len(means):
        raise MethodError(f"expected the same channels on both sides and one A_c each, got {len(a)}, {len(b)}, "
                          f"{len(means)}")
    total = sum(chi2_distance(x, y) / m for x, y, m in zip(a, b, means))
    return np.exp(-total)


def linear_kernel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.asarray(a, np.float64) @ np.asarray(b, np.float64).T


def svm_dual_cd(K: np.ndarray, y: np.ndarray, C: float, *, seed: int, tol: float = 1e-4,
                max_epochs: int = 2000) -> np.ndarray:
    """Dual coordinate descent for ``min_a 1/2 a^T Q a - 1^T a, 0 <= a <= C`` with ``Q = y y^T * K``.

    K: (N, N) precomputed kernel (bias included by the caller); y: (N,) in {-1, +1}. Returns alpha (N,).
    Stops when the largest projected-gradient violation over an epoch is below ``tol``.
    """
    n = len(y)
    alpha = np.zeros(n)
    f = np.zeros(n)                              # f = K (alpha * y)
    diag = np.maximum(np.diag(K), 1e-12)
    rng = np.random.default_rng(seed)
    for _ in range(max_epochs):
        worst = 0.0
        for i in rng.permutation(n):
            g = y[i] * f[i] - 1.0
            pg = min(g, 0.0) if alpha[i] <= 0 else (max(g, 0.0) if alpha[i] >= C else g)
            worst = max(worst, abs(pg))
            if pg == 0.0:
                continue
            new = min(max(alpha[i] - g / diag[i], 0.0), C)
            delta = new - alpha[i]
            if delta != 0.0:
                alpha[i] = new
                f += (delta * y[i]) * K[:, i]
        if worst < tol:
            break
    return alpha


@dataclass
class OneVsAllSVM:
    """One-vs-all SVMs on a precomputed kernel. ``fit(K_train, labels)``, ``decision(K_test_train)``."""

    C: float = 100.0
    seed: int = 0

    def fit(self, K: np.ndarray, labels: Sequence[str]) -> "OneVsAllSVM":
        labels = np.asarray(labels, dtype=object)
        self.classes = sorted(set(labels.tolist()))
        if len(self.classes) < 2:
            raise MethodError(f"one-vs-all needs at least two classes in training, got {self.classes}")
        Kb = np.asarray(K, np.float64) + 1.0     # bias as a constant feature
        coef = []
        for c in self.classes:
            y = np.where(labels == c, 1.0, -1.0)
            coef.append(svm_dual_cd(Kb, y, self.C, seed=self.seed) * y)
        self.coef = np.stack(coef)               # (C, N): alpha_i y_i per class
        return self

    def decision(self, K_test: np.ndarray) -> np.ndarray:
        """Scores (M, C) of test videos given their kernel with the training videos (M, N)."""
        return (np.asarray(K_test, np.float64) + 1.0) @ self.coef.T

    def predict(self, K_test: np.ndarray) -> list[str]:
        return [self.classes[i] for i in np.argmax(self.decision(K_test), axis=1)]
