"""Paper 003's skeleton pre-processing and most-informative-joint selection (sections 2.2 and 2.2.2). No torch.

Per sequence, in this order:

1. gap filling: Kinect dropouts (NaN) are linearly interpolated over time per joint and axis (a joint never
   seen stays at the torso);
2. *translation* (2.2.2): every frame is expressed relative to the torso (the layout's ``TORSO``/``Torso``
   joint, else the mean of its root joints, e.g. mid-hip for COCO-17);
3. *symmetrization* (2.2.2), training only: a mirrored copy (lateral axis negated, left/right joints swapped by
   the skeleton's ``flip_pairs``) is added as a new sample;
4. *normalization* (2.2.2, Eq. 3): ``D' = (D - min D) / (max D - min D)`` where the range is the subject's
   height, i.e. the extent of the sequence along the vertical axis (the paper first "determines the height of
   the subject"); min is taken per axis over the sequence and one scale serves all three axes, so body
   proportions survive;
5. resampling to a fixed number of frames (``N_frames = 30`` in 2.3) by linear interpolation over time.

Joint selection (2.2, Eq. 1-2): the entropy of a Gaussian fitted to a joint's position over a sequence,
``H = 1/2 (log 2 pi sigma^2 + 1)`` per axis, summed over the three axes (the entropy of a diagonal 3-D
Gaussian). Following Figure 3 (a histogram of the most informative joints), each training sequence votes for
its ``k`` highest-entropy joints and the ``k`` joints with the most votes are kept (ties: higher mean entropy,
then lower index). The selection is computed on the training fold only.

Rotation attributes: the paper's input also holds each joint's three OpenNI rotation angles (Psi, Theta, Phi).
Episodes carry positions only, so :func:`bone_angles` substitutes the direction angles of the joint's bone
(the angles between the parent-to-joint vector and the X, Y and Z axes), scaled to [0, 1] by pi. This is a
stated deviation: it carries the orientation of the limb, not its roll about its own axis.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bench.core.errors import ConfigError, MethodError
from bench.core.types import Episode, Skeleton

__all__ = ["Prepared", "fill_gaps", "torso_center", "mirror", "normalise", "resample", "bone_parents",
           "bone_angles", "gaussian_entropy", "select_joints", "prepare_sequence", "feature_tensor",
           "LATERAL_AXIS", "UP_AXIS"]

LATERAL_AXIS = 0   # x: right/left in every bench world frame (OpenNI axes, the simulator's frame)
UP_AXIS = 1        # y: up
_EPS = 1e-9


def fill_gaps(joints: np.ndarray) -> np.ndarray:
    """``(T, J, 3)`` with NaN dropouts linearly interpolated over time (held at the ends).

    A joint/axis that is NaN in every frame stays NaN; :func:`prepare_sequence` puts it at the torso.
    """
    x = np.array(joints, dtype=float, copy=True)
    t = np.arange(x.shape[0])
    flat = x.reshape(x.shape[0], -1)                      # (T, J*3) view
    for c in np.flatnonzero(~np.isfinite(flat).all(axis=0)):
        ok = np.isfinite(flat[:, c])
        if ok.any():
            flat[:, c] = np.interp(t, t[ok], flat[ok, c])
    return x


def torso_center(joints: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """``(T, 3)`` torso position per frame: the ``torso`` joint if the layout names one, else its root."""
    lower = [n.lower() for n in skeleton.joints]
    if "torso" in lower:
        return joints[:, lower.index("torso")]
    idx = list(skeleton.root) if skeleton.root else list(range(skeleton.num_joints))
    return np.nanmean(joints[:, idx], axis=1) if np.isnan(joints[:, idx]).any() else joints[:, idx].mean(axis=1)


def mirror(joints: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """The mirror image ``(T, J, 3)``: lateral axis negated, left/right joints swapped (``flip_pairs``)."""
    out = np.array(joints, dtype=float, copy=True)
    out[..., LATERAL_AXIS] *= -1.0
    for a, b in skeleton.flip_pairs:
        out[:, [a, b]] = out[:, [b, a]]
    return out


def normalise(joints: np.ndarray) -> np.ndarray:
    """Eq. 3 with the subject's height as the range: ``(D - min D) / height``, min per axis, ``(T, J, 3)``."""
    lo = joints.min(axis=(0, 1), keepdims=True)                            # (1, 1, 3)
    height = float(joints[..., UP_AXIS].max() - joints[..., UP_AXIS].min())
    return (joints - lo) / max(height, _EPS)


def resample(x: np.ndarray, frames: int) -> np.ndarray:
    """Linear resampling of ``x (T, ...)`` to ``(frames, ...)`` over the same time span."""
    t = x.shape[0]
    if t == frames:
        return np.array(x, dtype=float, copy=True)
    if t == 1:
        return np.repeat(np.asarray(x, dtype=float), frames, axis=0)
    pos = np.linspace(0.0, t - 1, frames)
    i0 = np.floor(pos).astype(int).clip(0, t - 2)
    w = (pos - i0).reshape(-1, *([1] * (x.ndim - 1)))
    return (1.0 - w) * x[i0] + w * x[i0 + 1]


def bone_parents(skeleton: Skeleton) -> np.ndarray:
    """``(J,)`` parent of each joint in a breadth-first tree over ``edges`` from the torso; -1 at roots."""
    n = skeleton.num_joints
    lower = [j.lower() for j in skeleton.joints]
    start = lower.index("torso") if "torso" in lower else (skeleton.root[0] if skeleton.root else 0)
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for a, b in skeleton.edges:
        nbrs[a].append(b)
        nbrs[b].append(a)
    parent = np.full(n, -2, dtype=int)
    for s in [start] + [j for j in range(n) if j != start]:  # disconnected pieces get their own roots
        if parent[s] != -2:
            continue
        parent[s] = -1
        queue = deque([s])
        while queue:
            u = queue.popleft()
            for v in nbrs[u]:
                if parent[v] == -2:
                    parent[v] = u
                    queue.append(v)
    return parent


def bone_angles(rel: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """``(T, J, 3)`` direction angles / pi in [0, 1] of each joint's bone (torso-relative input ``rel``).

    The bone of a root joint is its offset from the torso; a zero-length bone gets 0.5 (perpendicular).
    """
    par = np.where(parents < 0, -1, parents)
    base = np.where((par < 0)[None, :, None], 0.0, rel[:, np.maximum(par, 0)])
    v = rel - base                                                         # (T, J, 3)
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    cos = np.divide(v, norm, out=np.zeros_like(v), where=norm > _EPS)
    return np.arccos(np.clip(cos, -1.0, 1.0)) / np.pi


def gaussian_entropy(joints: np.ndarray) -> np.ndarray:
    """Eq. 1-2: ``(J,)`` entropy (nats) of a diagonal Gaussian fitted to each joint of ``joints (T, J, 3)``.

    ``sigma^2 = sum (I - mean I)^2 / N`` over the N frames, per axis; ``H = sum_axes 1/2 (log 2 pi sigma^2 + 1)``.
    A joint that does not move (variance 0, e.g. the torso after translation) gets a variance floor of 1e-12.
    """
    var = joints.var(axis=0)                                               # (J, 3), population variance
    return (0.5 * (np.log(2.0 * np.pi * np.maximum(var, 1e-12)) + 1.0)).sum(axis=-1)


def select_joints(sequences: Sequence[np.ndarray], k: int) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
    """The ``k`` most informative joints over training sequences ``(T, J, 3)`` (Figure 3's histogram).

    Returns (selected joint indices in ascending order, votes (J,), mean entropy (J,)).
    """
    if not sequences:
        raise MethodError("joint selection needs at least one training sequence")
    ent = np.stack([gaussian_entropy(s) for s in sequences])               # (N, J)
    num_joints = ent.shape[1]
    if not 1 <= k <= num_joints:
        raise ConfigError(f"expected 1 <= joints <= {num_joints} (the layout's joint count), got {k}")
    votes = np.zeros(num_joints, dtype=int)
    for row in ent:
        votes[np.argsort(-row, kind="stable")[:k]] += 1
    mean = ent.mean(axis=0)
    order = np.lexsort((np.arange(num_joints), -mean, -votes))             # votes, then entropy, then index
    return tuple(sorted(int(j) for j in order[:k])), votes, mean


@dataclass(frozen=True, slots=True)
class Prepared:
    """One pre-processed sequence: positions and bone angles, resampled."""

    positions: np.ndarray    # (frames, J, 3) torso-relative, height-normalised (Eq. 3), dimensionless
    angles: np.ndarray       # (frames, J, 3) bone direction angles / pi in [0, 1]


def prepare_sequence(episode: Episode, frames: int, *, mirrored: bool = False) -> Prepared:
    """Steps 1-5 of the module docstring for one episode (``mirrored``: its symmetrized copy)."""
    if episode.joints3d is None:
        raise MethodError(f"episode {episode.id!r} of {episode.dataset!r} has no joints3d; "
                          f"the skeleton methods need 3-D joints")
    raw = np.asarray(episode.joints3d, dtype=float)
    if raw.ndim != 3 or raw.shape[1:] != (episode.skeleton.num_joints, 3) or raw.shape[0] == 0:
        raise MethodError(f"episode {episode.id!r}: expected joints3d (T, {episode.skeleton.num_joints}, 3) "
                          f"with T >= 1, got {raw.shape}")
    x = fill_gaps(raw)
    center = torso_center(x, episode.skeleton)
    if not np.isfinite(center).all():
        raise MethodError(f"episode {episode.id!r}: the torso is never observed, so it cannot be the origin")
    rel = np.nan_to_num(x - center[:, None, :], nan=0.0)                   # (T, J, 3) metres
    if mirrored:
        rel = mirror(rel, episode.skeleton)
    angles = bone_angles(rel, bone_parents(episode.skeleton))
    return Prepared(positions=resample(normalise(rel), frames), angles=resample(angles, frames))


def feature_tensor(prep: Prepared, joints: Sequence[int], attributes: str) -> np.ndarray:
    """The network input of 2.3: ``(N_attributes, N_joint, N_frames)`` float32.

    attributes "position+angles": x, y, z, Theta, Phi, Psi (6); "position": x, y, z (3).
    """
    idx = list(joints)
    parts = [prep.positions[:, idx]]
    if attributes == "position+angles":
        parts.append(prep.angles[:, idx])
    return np.concatenate(parts, axis=-1).transpose(2, 1, 0).astype(np.float32)   # (A, J, frames)
