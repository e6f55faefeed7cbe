"""Video encodings of paper 002 section 4: BoVW, VLAD and Fisher vectors, with k-means, a diagonal GMM and PCA.

numpy only, seeded and deterministic (fixed-order float64 arithmetic on a generator-seeded sample).

- **BoVW** (Wang et al. 2011; paper: ``K = 4000`` words from a random subset of training features): each
  descriptor votes for its nearest word; the histogram is L1-normalised (``K`` dims).
- **VLAD** (Jegou et al. 2010): per word, the sum of residuals ``x - c_k`` of the descriptors assigned to it
  (``K D`` dims), signed-square-rooted and L2-normalised (Jegou et al. 2012).
- **Fisher vector** (Perronnin et al. 2010, "improved" FV; paper: ``K = 256`` Gaussians after PCA halving the
  descriptor dimension): gradients with respect to the means and standard deviations of a diagonal GMM
  (``2 K D`` dims), signed-square-rooted and L2-normalised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.core.errors import MethodError

__all__ = ["kmeans", "assign", "Pca", "fit_pca", "Gmm", "fit_gmm", "bovw", "vlad", "fisher_vector"]

_CHUNK = 4096   # rows per block of distance computations (memory: CHUNK x K floats)


def _sqdist(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances (N, K) between rows of x (N, D) and c (K, D), float64."""
    d = (x * x).sum(1)[:, None] - 2.0 * x @ c.T + (c * c).sum(1)[None, :]
    return np.maximum(d, 0.0)


def assign(x: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Index (N,) of the nearest centre of each row of ``x``; ties go to the lower index."""
    x = np.asarray(x, np.float64)
    c = np.asarray(centres, np.float64)
    out = np.empty(len(x), np.int64)
    for a in range(0, len(x), _CHUNK):
        out[a:a + _CHUNK] = np.argmin(_sqdist(x[a:a + _CHUNK], c), axis=1)
    return out


def _group_sums(x: np.ndarray, lab: np.ndarray, k: int) -> np.ndarray:
    """Row sums (k, D) of ``x`` per label (a stable sort and ``reduceat``; np.add.at is far slower)."""
    order = np.argsort(lab, kind="stable")
    sl = lab[order]
    starts = np.flatnonzero(np.r_[True, sl[1:] != sl[:-1]])
    out = np.zeros((k, x.shape[1]))
    out[sl[starts]] = np.add.reduceat(x[order], starts, axis=0)
    return out


def kmeans(x: np.ndarray, k: int, *, seed: int, iters: int = 25, tol: float = 1e-6) -> np.ndarray:
    """Lloyd's k-means with k-means++ seeding: centres (k, D) float64.

    With fewer distinct rows than ``k``, the surplus centres repeat existing ones (they stay empty).
    An empty cluster is re-seeded at the point farthest from its centre.
    """
    x = np.asarray(x, np.float64)
    if x.ndim != 2 or len(x) == 0:
        raise MethodError(f"k-means needs a non-empty (N, D) array, got shape {x.shape}")
    rng = np.random.default_rng(seed)
    n = len(x)
    centres = np.empty((k, x.shape[1]))
    centres[0] = x[rng.integers(n)]
    d2 = _sqdist(x, centres[:1])[:, 0]
    for j in range(1, k):
        total = d2.sum()
        idx = int(rng.choice(n, p=d2 / total)) if total > 0 else int(rng.integers(n))
        centres[j] = x[idx]
        d2 = np.minimum(d2, _sqdist(x, centres[j:j + 1])[:, 0])
    prev = np.inf
    for _ in range(iters):
        lab = assign(x, centres)
        counts = np.bincount(lab, minlength=k)
        sums = _group_sums(x, lab, k)
        nonempty = counts > 0
        centres[nonempty] = sums[nonempty] / counts[nonempty, None]
        dist = ((x - centres[lab]) ** 2).sum(1)
        for j in np.flatnonzero(~nonempty):
            far = int(np.argmax(dist))
            if dist[far] <= 0:
                break
            centres[j] = x[far]
            dist[far] = 0.0
        inertia = float(dist.sum())
        if prev - inertia <= tol * max(prev, 1e-12):
            break
        prev = inertia
    return centres


@dataclass(frozen=True, slots=True, eq=False)
class Pca:
    mean: np.ndarray          # (D,)
    components: np.ndarray    # (d, D) rows are principal axes, decreasing variance

    def transform(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, np.float64) - self.mean) @ self.components.T


def fit_pca(x: np.ndarray, dim: int) -> Pca:
    """PCA to ``dim`` dimensions (SVD of the centred data; component signs fixed so the largest |entry| > 0)."""
    x = np.asarray(x, np.float64)
    mean = x.mean(0)
    _, _, vt = np.linalg.svd(x - mean, full_matrices=False)
    comps = vt[:dim]
    flip = np.sign(comps[np.arange(len(comps)), np.argmax(np.abs(comps), axis=1)])
    comps = comps * np.where(flip == 0, 1.0, flip)[:, None]
    if len(comps) < dim:                       # fewer samples than dimensions: pad with zero axes
        comps = np.vstack([comps, np.zeros((dim - len(comps), x.shape[1]))])
    return Pca(mean, comps)


@dataclass(frozen=True, slots=True, eq=False)
class Gmm:
    weights: np.ndarray       # (K,)
    means: np.ndarray         # (K, D)
    variances: np.ndarray     # (K, D) diagonal

    def posteriors(self, x: np.ndarray) -> np.ndarray:
        """Soft assignments gamma (N, K), rows sum to 1."""
        x = np.asarray(x, np.float64)
        inv = 1.0 / self.variances
        logdet = np.log(self.variances).sum(1)
        ll = -0.5 * ((x * x) @ inv.T - 2.0 * x @ (self.means * inv).T + (self.means ** 2 * inv).sum(1)
                     + logdet + x.shape[1] * np.log(2 * np.pi)) + np.log(self.weights)
        ll -= ll.max(1, keepdims=True)
        g = np.exp(ll)
        g /= g.sum(1, keepdims=True)
        g[g < 1e-8] = 0.0          # negligible responsibilities: also keeps denormals out of the BLAS calls
        return g


def fit_gmm(x: np.ndarray, k: int, *, seed: int, iters: int = 30, var_floor: float = 1e-3) -> Gmm:
    """EM for a diagonal GMM initialised from k-means; variances floored at ``var_floor`` times the data's."""
    x = np.asarray(x, np.float64)
    means = kmeans(x, k, seed=seed, iters=10)
    floor = var_floor * np.maximum(x.var(0), 1e-12)
    lab = assign(x, means)
    variances = np.empty_like(means)
    weights = np.empty(k)
    for j in range(k):
        pts = x[lab == j]
        variances[j] = np.maximum(pts.var(0) if len(pts) > 1 else x.var(0), floor)
        weights[j] = max(len(pts), 1)
    gmm = Gmm(weights / weights.sum(), means, variances)
    for _ in range(iters):
        g = gmm.posteriors(x)                                       # E step
        nk = g.sum(0) + 1e-10
        means = (g.T @ x) / nk[:, None]                             # M step
        variances = np.maximum((g.T @ (x * x)) / nk[:, None] - means ** 2, floor)
        gmm = Gmm(nk / nk.sum(), means, variances)
    return gmm


def _power_l2(v: np.ndarray) -> np.ndarray:
    v = np.sign(v) * np.sqrt(np.abs(v))
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def bovw(x: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """L1-normalised histogram (K,) of nearest-word assignments of descriptors ``x (N, D)``; zeros if N = 0."""
    k = len(centres)
    if len(x) == 0:
        return np.zeros(k)
    h = np.bincount(assign(x, centres), minlength=k).astype(np.float64)
    return h / h.sum()


def vlad(x: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """VLAD (K D,): summed residuals per nearest word, signed square root, L2; zeros if N = 0."""
    k, d = centres.shape
    if len(x) == 0:
        return np.zeros(k * d)
    x = np.asarray(x, np.float64)
    lab = assign(x, centres)
    v = _group_sums(x - centres[lab], lab, k)
    return _power_l2(v.ravel())


def fisher_vector(x: np.ndarray, gmm: Gmm) -> np.ndarray:
    """Improved Fisher vector (2 K D,): [d/d mu, d/d sigma] normalised by the Fisher information, then signed
    square root and L2 (Perronnin, Sanchez & Mensink 2010); zeros if N = 0."""
    k, d = gmm.means.shape
    if len(x) == 0:
        return np.zeros(2 * k * d)
    x = np.asarray(x, np.float64)
    g = gmm.posteriors(x)                                            # (N, K)
    n = len(x)
    sigma = np.sqrt(gmm.variances)
    s0 = g.sum(0)                                                    # (K,)
    s1 = g.T @ x                                                     # (K, D)
    s2 = g.T @ (x * x)
    u = (s1 - s0[:, None] * gmm.means) / sigma                      # sum gamma (x - mu) / sigma
    v = (s2 - 2 * s1 * gmm.means + s0[:, None] * gmm.means ** 2) / gmm.variances - s0[:, None]
    u /= n * np.sqrt(gmm.weights)[:, None]
    v /= n * np.sqrt(2 * gmm.weights)[:, None]
    return _power_l2(np.concatenate([u.ravel(), v.ravel()]))
