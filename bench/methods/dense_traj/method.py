"""Dense-trajectory gesture recognition of paper 002 section 4 as bench Methods: ``dt-bovw``, ``dt-vlad``,
``dt-fisher`` (and ``-bbox`` variants with the section 4.1 background filtering on).

Pipeline (Fig. 7): dense trajectories with Trajectory, HOG, HOF and MBH descriptors (:mod:`.tracking`,
:mod:`.descriptors`) -> per-descriptor encoding of the video (:mod:`.encodings`) -> one-vs-all SVMs
(:mod:`.svm`): BoVW with the multichannel chi2 kernel of Eq. 5; VLAD and Fisher vectors concatenated over
descriptors with linear SVMs. Input: the episode's video (``ep.frames()``: the labelled segment). Colour
frames are taken as BGR (what the gestures adapter reads), grey frames pass through.

Background filtering (4.1, Fig. 10, Table 4) with ``bbox_filter=True``: ``bbox_mode="augment"`` (the paper's)
appends, per descriptor, a second encoding of only the trajectories inside the subject's box to the
whole-frame one (for BoVW: an extra chi2 channel of Eq. 5); ``"reject"`` keeps only the trajectories inside
the box. The box source is documented in :mod:`.boxes`.

Caches: trajectories per video under ``<cache>/dense-traj-features`` keyed by the grey frames' bytes and the
tracking parameters (so leave-one-subject-out folds extract each video once); fitted models under
``<cache>`` keyed by (method, config hash, training-set fingerprint over the frame hashes, labels and boxes,
seed), where ``<cache>`` is ``$BENCH_CACHE/checkpoints`` or ``~/.cache/hri-bench/checkpoints``. Written atomically.
A checkpoint holds the encoders and the SVMs: for BoVW the dual coefficients with the training histograms (the
chi2 kernel needs them), for VLAD and Fisher the linear SVMs' weights and biases (one row per class; an earlier
checkpoint with the dual coefficients and training vectors still loads, into the same weights).

Kept as one module: the six registered variants (BoVW, VLAD, Fisher, each with and without the box filter) share
one pipeline (extract, encode, SVM) and its feature cache.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from bench.methods.base import Method, config_from_dict, config_hash
from bench.methods.dense_traj.boxes import inside_box, subject_boxes
from bench.methods.dense_traj.descriptors import CHANNELS
from bench.methods.dense_traj.encodings import Gmm, Pca, bovw, fisher_vector, fit_gmm, fit_pca, kmeans, vlad
from bench.methods.dense_traj.svm import OneVsAllSVM, channel_means, linear_kernel, multichannel_kernel
from bench.methods.dense_traj.tracking import DenseTracker, TrackParams, Trajectories, extract, grey_frames
from bench.methods.common import fit_cached
from bench.core.errors import ConfigError, MethodError
from bench.core.cache import checkpoint_dir, fit_path, load_cached, load_or_fit, npz_bytes
from bench.core.files import atomic_write_bytes
from bench.core.hashing import bytes_hash, stable_hash
from bench.core.types import Episode, Prediction

__all__ = ["DenseTrajConfig", "DenseTrajectories", "DTBoVW", "DTVLAD", "DTFisher", "DTBoVWBox", "DTVLADBox",
           "DTFisherBox", "video_features"]

LABEL = "action"
ENCODINGS = ("bovw", "vlad", "fisher")
_FEATURE_VERSION = "1"       # bump when tracking/descriptor outputs change (part of the feature-cache key)


@dataclass(frozen=True, slots=True)
class DenseTrajConfig:
    """Small by default (160x120, every 2nd frame, one scale, small codebooks); :meth:`full` is the paper's."""

    encoding: str = "bovw"                 # "bovw" (chi2 multichannel SVM) | "vlad" | "fisher" (linear SVMs)
    descriptors: tuple[str, ...] = CHANNELS  # channels used; all four = Table 2's "combined" row
    bbox_filter: bool = False              # section 4.1 background filtering with the subject's box
    bbox_mode: str = "augment"             # "augment": box-only encoding appended (paper, Fig. 10) | "reject"
    bbox_margin: float = 0.15              # box from joints enlarged by this fraction of its size per side
    input_scale: float = 0.5               # frames resized by this factor (4.2 on-line mode: 0.5); Wang: 1.0
    frame_step: int = 2                    # every n-th frame (4.2 on-line mode: 2); Wang: 1
    scales: int = 1                        # spatial scales (Wang: 8, capped by the image size)
    stride: int = 5                        # W, dense-sampling step in pixels (Wang: 5)
    length: int = 15                       # L, trajectory length in frames (Wang: 15)
    k_bovw: int = 64                       # BoVW words (paper: 4000)
    k_vlad: int = 16                       # VLAD words (paper: not stated; 256 in full, as its FV)
    k_gmm: int = 16                        # Fisher-vector Gaussians (paper: 256)
    pca_ratio: float = 0.5                 # Fisher: PCA keeps this fraction of each descriptor's dims (paper: 1/2)
    codebook_samples: int = 20000          # random training trajectories for k-means / GMM (Wang: 100000)
    svm_c: float = 100.0                   # SVM soft-margin C (Wang et al.: 100)

    def __post_init__(self) -> None:
        if self.encoding not in ENCODINGS:
            raise ConfigError(f"DenseTrajConfig.encoding must be one of {', '.join(ENCODINGS)}, got "
                              f"{self.encoding!r}")
        descs = tuple(self.descriptors) if isinstance(self.descriptors, (list, tuple)) else None
        if not descs or any(d not in CHANNELS for d in descs) or len(set(descs)) != len(descs):
            raise ConfigError(f"DenseTrajConfig.descriptors must be distinct names among {', '.join(CHANNELS)}, "
                              f"got {self.descriptors!r}")
        object.__setattr__(self, "descriptors", descs)
        if not isinstance(self.bbox_filter, bool):
            raise ConfigError(f"DenseTrajConfig.bbox_filter must be true or false, got {self.bbox_filter!r}")
        if self.bbox_mode not in ("augment", "reject"):
            raise ConfigError(f"DenseTrajConfig.bbox_mode must be 'augment' or 'reject', got {self.bbox_mode!r}")
        for name in ("frame_step", "scales", "stride", "length", "k_bovw", "k_vlad", "k_gmm", "codebook_samples"):
            v = getattr(self, name)
            low = 3 if name == "length" else 1
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= low):
                raise ConfigError(f"DenseTrajConfig.{name} must be an int >= {low}, got {v!r}")
        for name, lo, hi in (("input_scale", 0.0, 4.0), ("pca_ratio", 0.0, 1.0), ("bbox_margin", -0.5, 2.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and lo < v <= hi):
                raise ConfigError(f"DenseTrajConfig.{name} must be in ({lo}, {hi}], got {v!r}")
        if not (isinstance(self.svm_c, (int, float)) and np.isfinite(self.svm_c) and self.svm_c > 0):
            raise ConfigError(f"DenseTrajConfig.svm_c must be a positive number, got {self.svm_c!r}")

    @classmethod
    def full(cls, **overrides: Any) -> "DenseTrajConfig":
        """Paper 002 / Wang et al.: native resolution, every frame, 8 scales, stride 5, K = 4000 BoVW words,
        K = 256 Gaussians (and VLAD words), 100000 codebook samples."""
        return replace(cls(input_scale=1.0, frame_step=1, scales=8, stride=5, k_bovw=4000, k_vlad=256, k_gmm=256,
                           codebook_samples=100000), **overrides)

    def track_params(self) -> TrackParams:
        return TrackParams(stride=self.stride, scales=self.scales, length=self.length)


# ------------------------------------------------------------------------------------------ features
_FRAME_HASHES: dict[tuple, str] = {}     # in-process memo: episode identity -> hash of its grey frames


def _identity(ep: Episode) -> tuple:
    m = ep.meta if isinstance(ep.meta, dict) else dict(ep.meta)
    return (ep.dataset, ep.id, str(m.get("video", "")), m.get("start_frame"), m.get("end_frame"), ep.num_frames)


def _feature_key(grey: np.ndarray, cfg: DenseTrajConfig) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({"v": _FEATURE_VERSION, "track": asdict(cfg.track_params()), "scale": cfg.input_scale,
                         "step": cfg.frame_step, "shape": list(grey.shape)}, sort_keys=True).encode())
    h.update(np.ascontiguousarray(grey).tobytes())
    return h.hexdigest()[:24]


def _feature_path(key: str) -> Path:
    return checkpoint_dir() / "dense-traj-features" / f"{key}.npz"


def _read_frames(ep: Episode) -> list[np.ndarray]:
    if ep.frames is None:
        raise MethodError(f"dense trajectories need video: episode {ep.id!r} of {ep.dataset!r} has no frames")
    return list(ep.frames())


def video_features(ep: Episode, cfg: DenseTrajConfig, *, use_cache: bool = True) -> tuple[Trajectories, str]:
    """Trajectories of ``ep``'s video under ``cfg``'s tracking parameters, and the frames' hash (cache key)."""
    ident = _identity(ep) + (cfg.input_scale, cfg.frame_step, cfg.track_params())
    key = _FRAME_HASHES.get(ident)
    if use_cache and key is not None:      # the frames were hashed before in this process: no need to read them
        hit, cached = load_cached(_feature_path(key), _read_features)
        if hit:
            return cached, key
    frames = _read_frames(ep)
    if not frames:
        raise MethodError(f"episode {ep.id!r}: the video segment has no frames")
    height, width = np.asarray(frames[0]).shape[:2]
    grey = grey_frames(frames, input_scale=cfg.input_scale, frame_step=cfg.frame_step)
    key = _feature_key(grey, cfg)
    _FRAME_HASHES[ident] = key
    tr, _ = load_or_fit(_feature_path(key), lambda: extract(grey, cfg.track_params(), to_original=width / grey.shape[2],
                                                            frame_step=cfg.frame_step),
                        serialise=_feature_bytes, deserialise=_read_features, use_cache=use_cache, model=False)
    return tr, key


_FEATURE_ARRAYS = ("points", "start", "scale", *(f"d_{k}" for k in CHANNELS))


def _feature_bytes(tr: Trajectories) -> bytes:
    return npz_bytes(points=tr.points, start=tr.start, scale=tr.scale, **{f"d_{k}": v for k, v in tr.desc.items()})


def _read_features(path: Path) -> Trajectories:
    """The cached trajectories at ``path``; raises when they cannot be read or an array is missing."""
    from bench.core import safe_io

    z = safe_io.load_npz(path)
    missing = [k for k in _FEATURE_ARRAYS if k not in z]
    if missing:
        raise KeyError(", ".join(missing))
    return Trajectories(z["points"], z["start"], z["scale"], {k: z[f"d_{k}"] for k in CHANNELS})


@dataclass(frozen=True, slots=True, eq=False)
class _Video:
    traj: Trajectories
    inside: np.ndarray | None      # (N,) bool, trajectories inside the subject's box (None: filter off)
    key: str                       # hash of the frames (and box) for fingerprints


class DenseTrajectories(Method):
    """Paper 002's gesture classifier: dense trajectories + BoVW / VLAD / Fisher + one-vs-all SVMs.

    ``class_scores (C,)``: the one-vs-all SVM decision values in ``self.classes`` order.
    """

    name = "dense-traj"
    version = "2"       # 2: each video scored on its own in predict (no dependence on the other videos)
    exact_numerics = False   # k-means / GMM codebooks and SVMs trained iteratively
    seeded = True            # the seed sets its random initialisation and sampling
    tasks = ("action",)
    Config = DenseTrajConfig
    default_overrides: dict[str, Any] = {}

    def __init__(self, config: DenseTrajConfig | None = None, *, seed: int = 0):
        if config is None:
            config = DenseTrajConfig(**type(self).default_overrides)
        super().__init__(config, seed=seed)
        self.use_cache = True
        self.loaded_from_cache = False
        self.box_source = ""                 # where the last boxes came from (see .boxes)
        self.classes: list[str] = []
        self._enc: dict[str, dict[str, np.ndarray]] = {}   # channel -> fitted encoder arrays
        self._train_x: list[np.ndarray] = []               # BoVW: per encoded channel, (N_train, dim)
        self._means = np.zeros(0)                          # A_c of Eq. 5 (BoVW)
        self._svm: OneVsAllSVM | None = None               # BoVW: the dual SVMs on the chi2 kernel
        self._primal: tuple[np.ndarray, np.ndarray] | None = None   # VLAD / Fisher: (W (C, D), b (C,))

    # ------------------------------------------------------------------------------------------ features
    def _video(self, ep: Episode) -> _Video:
        cfg = self.config
        tr, key = video_features(ep, cfg, use_cache=self.use_cache)
        inside = None
        if cfg.bbox_filter:
            boxes, self.box_source = subject_boxes(ep, cfg.bbox_margin)
            inside = inside_box(tr.points, tr.start, boxes, 1)
            key = bytes_hash(key.encode() + np.nan_to_num(boxes).astype(np.float32).tobytes(), 24)
        return _Video(tr, inside, key)

    def _channels(self) -> list[tuple[str, bool]]:
        """Encoded channels: (descriptor, box-only) pairs."""
        cfg = self.config
        if cfg.bbox_filter and cfg.bbox_mode == "augment":
            return [(d, b) for d in cfg.descriptors for b in (False, True)]
        return [(d, cfg.bbox_filter) for d in cfg.descriptors]

    @staticmethod
    def _rows(v: _Video, box_only: bool) -> np.ndarray:
        return v.inside if (box_only and v.inside is not None) else np.ones(len(v.traj), bool)

    # ------------------------------------------------------------------------------------------ encoders
    def _fit_encoders(self, videos: Sequence[_Video]) -> None:
        cfg = self.config
        rng = np.random.default_rng(self.seed)
        reject = cfg.bbox_filter and cfg.bbox_mode == "reject"
        pools = [np.flatnonzero(self._rows(v, reject)) for v in videos]
        total = sum(len(p) for p in pools)
        if total == 0:
            raise MethodError(f"{self.name}: no valid trajectories in the training videos (static or empty video?)")
        # one random subset of trajectories, shared by every descriptor (Wang et al. sample features)
        owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(pools)])
        row = np.concatenate(pools)
        pick = np.sort(rng.choice(total, size=min(cfg.codebook_samples, total), replace=False))
        self._enc = {}
        for d in cfg.descriptors:
            x = np.concatenate([videos[o].traj.desc[d][row[pick[owner[pick] == o]]] for o in np.unique(owner[pick])])
            x = x.astype(np.float64)
            if cfg.encoding == "bovw":
                self._enc[d] = {"centres": kmeans(x, cfg.k_bovw, seed=self.seed)}
            elif cfg.encoding == "vlad":
                self._enc[d] = {"centres": kmeans(x, cfg.k_vlad, seed=self.seed)}
            else:
                dim = max(1, int(round(x.shape[1] * cfg.pca_ratio)))
                pca = fit_pca(x, dim)
                gmm = fit_gmm(pca.transform(x), cfg.k_gmm, seed=self.seed)
                self._enc[d] = {"pca_mean": pca.mean, "pca_components": pca.components, "weights": gmm.weights,
                                "means": gmm.means, "variances": gmm.variances}

    def _encode_one(self, x: np.ndarray, d: str) -> np.ndarray:
        e, enc = self._enc[d], self.config.encoding
        if enc == "bovw":
            return bovw(x, e["centres"])
        if enc == "vlad":
            return vlad(x, e["centres"])
        pca = Pca(e["pca_mean"], e["pca_components"])
        gmm = Gmm(e["weights"], e["means"], e["variances"])
        return fisher_vector(pca.transform(x) if len(x) else x[:, :0], gmm)

    def _encode(self, videos: Sequence[_Video]) -> list[np.ndarray]:
        """Per encoded channel, the videos' vectors (N, dim)."""
        return [np.stack([self._encode_one(v.traj.desc[d][self._rows(v, box)], d) for v in videos])
                for d, box in self._channels()]

    def _kernel(self, a: list[np.ndarray], b: list[np.ndarray]) -> np.ndarray:
        if self.config.encoding == "bovw":
            return multichannel_kernel(a, b, self._means)
        return linear_kernel(np.concatenate(a, axis=1), np.concatenate(b, axis=1))

    # -------------------------------------------------------------------------------------------- fit
    def fit(self, train: Sequence[Episode], task: str) -> None:
        if task not in self.tasks:
            raise ConfigError(f"{self.name} supports task 'action', got {task!r}")
        if not train:
            raise MethodError(f"{self.name}: fit needs at least one training episode")
        missing = [ep.id for ep in train if LABEL not in ep.labels]
        if missing:
            raise MethodError(f"{self.name}: training episodes without an {LABEL!r} label: {missing[:3]}")
        videos = [self._video(ep) for ep in train]
        labels = [ep.labels[LABEL] for ep in train]
        fp = stable_hash([[v.key, lab] for v, lab in zip(videos, labels)], 16, sort_keys=False, default=None)
        path = fit_path(self.name, config_hash(self), fp, self.seed, suffix=".npz")
        self.loaded_from_cache = fit_cached(self, path, lambda: self._train(videos, labels))

    def _train(self, videos: Sequence[_Video], labels: Sequence[str]) -> None:
        self._fit_encoders(videos)
        self._train_x = self._encode(videos)
        if self.config.encoding == "bovw":
            self._means = channel_means(self._train_x)
        svm = OneVsAllSVM(C=self.config.svm_c, seed=self.seed).fit(self._kernel(self._train_x, self._train_x), labels)
        self.classes = list(svm.classes)
        if self.config.encoding == "bovw":
            self._svm = svm
        else:
            self._set_primal(svm.coef, self._train_x)

    def _set_primal(self, coef: np.ndarray, train_x: Sequence[np.ndarray]) -> None:
        """A linear SVM kept as its weights: the dual's decision ``(x X^T + 1) coef^T`` is ``x W^T + b`` with
        ``W = coef X`` and ``b = coef 1``, so the training videos' vectors need not be kept (a Fisher checkpoint
        holds C rows instead of N per channel) and a video costs one product with W."""
        x = np.concatenate([np.asarray(t, np.float64) for t in train_x], axis=1)
        coef = np.asarray(coef, np.float64)
        self._primal = (coef @ x, coef.sum(axis=1))
        self._train_x, self._svm = [], None

    # ---------------------------------------------------------------------------------------- predict
    def _check(self) -> None:
        if self._svm is None and self._primal is None:
            raise MethodError(f"{self.name}: predict called before fit (or load)")

    def scores_of(self, videos: Sequence[_Video]) -> np.ndarray:
        """One-vs-all decision values (N, C) of encoded videos."""
        self._check()
        x = self._encode(videos)
        if self._primal is not None:
            w, b = self._primal
            return np.concatenate(x, axis=1) @ w.T + b
        return self._svm.decision(self._kernel(x, self._train_x))

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        if not episodes:
            return []
        self._check()
        # each video scored on its own: the SVM's kernel products over several videos round a video's scores
        # differently with others beside it, and a prediction must not depend on its neighbours
        scores = [self.scores_of([self._video(ep)])[0] for ep in episodes]
        return [Prediction(episode_id=ep.id, label=self.classes[int(np.argmax(s))], class_scores=s)
                for ep, s in zip(episodes, scores)]

    def classify_trajectories(self, traj: Trajectories, inside: np.ndarray | None = None) -> tuple[str, np.ndarray]:
        """Label and scores of one video given its trajectories (the on-line mode's segment classifier)."""
        if self.config.bbox_filter and inside is None:
            inside = np.ones(len(traj), bool)      # no box on-line: every trajectory counts as the subject's
        s = self.scores_of([_Video(traj, inside, "")])[0]
        return self.classes[int(np.argmax(s))], s

    def latency_step(self, episode: Episode):
        """One real-time step at batch 1: one frame of dense-trajectory tracking and description at the
        configured resolution (what the on-line mode does per frame; encoding runs once per segment)."""
        cfg = self.config
        frames = _read_frames(episode)
        grey = grey_frames(frames, input_scale=cfg.input_scale, frame_step=cfg.frame_step)
        width = np.asarray(frames[0]).shape[1]
        state = {"k": 0, "tracker": None}

        def step():
            if state["tracker"] is None or state["k"] == len(grey):
                state["tracker"] = DenseTracker(cfg.track_params(), grey.shape[2], grey.shape[1],
                                                to_original=width / grey.shape[2], frame_step=cfg.frame_step)
                state["k"] = 0
            out = state["tracker"].push(grey[state["k"]])
            state["k"] += 1
            return out

        return step

    # ------------------------------------------------------------------------------------- checkpoints
    def checkpoint_bytes(self) -> bytes:
        """What :meth:`save` writes (and the checkpoint cache holds)."""
        self._check()
        if self._primal is not None:           # VLAD / Fisher: the linear SVMs' weights and biases
            arrays: dict[str, np.ndarray] = {"weights": self._primal[0], "bias": self._primal[1]}
        else:                                  # BoVW: the dual coefficients, the training histograms, A_c
            arrays = {"coef": self._svm.coef, "means": self._means}
            for i, x in enumerate(self._train_x):
                arrays[f"train_{i}"] = x
        for d, e in self._enc.items():
            for k, v in e.items():
                arrays[f"enc_{d}_{k}"] = v
        meta = {"config": self.config_dict(), "seed": self.seed, "version": self.version, "name": self.name,
                "classes": self.classes, "channels": len(self._train_x)}   # 0 channels: the linear SVMs' weights
        return npz_bytes(meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **arrays)

    def save(self, path: Path) -> None:
        atomic_write_bytes(Path(path), self.checkpoint_bytes())

    def load(self, path: Path) -> None:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode())
            if meta.get("version") != self.version:
                raise MethodError(f"{path}: checkpoint of {self.name} version {meta.get('version')}, expected "
                                  f"{self.version}")
            cfg = dict(meta["config"])
            cfg["descriptors"] = tuple(cfg["descriptors"])
            self.config = config_from_dict(DenseTrajConfig, cfg)
            self.seed = int(meta["seed"])
            self.classes = list(meta["classes"])
            self._enc = {}
            for key in z.files:
                if key.startswith("enc_"):
                    d, k = key[4:].split("_", 1)
                    self._enc.setdefault(d, {})[k] = np.asarray(z[key])
            self._svm, self._primal, self._train_x = None, None, []
            if "weights" in z.files:
                self._primal = (np.asarray(z["weights"]), np.asarray(z["bias"]))
                return
            train_x = [np.asarray(z[f"train_{i}"]) for i in range(int(meta["channels"]))]
            if self.config.encoding != "bovw":   # a linear SVM saved as its dual (earlier layout): kept as weights
                self._set_primal(np.asarray(z["coef"]), train_x)
                return
            self._train_x, self._means = train_x, np.asarray(z["means"])
            svm = OneVsAllSVM(C=self.config.svm_c, seed=self.seed)
            svm.classes, svm.coef = list(self.classes), np.asarray(z["coef"])
            self._svm = svm


class DTBoVW(DenseTrajectories):
    """Dense trajectories, BoVW, multichannel chi2-kernel SVMs (paper 002, Table 2 'BoW')."""

    name = "dt-bovw"
    default_overrides = {"encoding": "bovw"}


class DTVLAD(DenseTrajectories):
    """Dense trajectories, VLAD, linear SVMs (paper 002, Table 2 'VLAD')."""

    name = "dt-vlad"
    default_overrides = {"encoding": "vlad"}


class DTFisher(DenseTrajectories):
    """Dense trajectories, Fisher vectors after PCA to half the dimension, linear SVMs (Table 2 'Fisher')."""

    name = "dt-fisher"
    default_overrides = {"encoding": "fisher"}


class DTBoVWBox(DTBoVW):
    """dt-bovw with the subject's-box BoVW histogram appended (paper 002 section 4.1, Table 4)."""

    name = "dt-bovw-bbox"
    default_overrides = {"encoding": "bovw", "bbox_filter": True}


class DTVLADBox(DTVLAD):
    name = "dt-vlad-bbox"
    __doc__ = "dt-vlad with the subject's-box VLAD appended (section 4.1 applied to VLAD)."
    default_overrides = {"encoding": "vlad", "bbox_filter": True}


class DTFisherBox(DTFisher):
    name = "dt-fisher-bbox"
    __doc__ = "dt-fisher with the subject's-box Fisher vector appended (section 4.1 applied to Fisher vectors)."
    default_overrides = {"encoding": "fisher", "bbox_filter": True}
