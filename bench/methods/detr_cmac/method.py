"""detr-cmac: paper 000's improved DETR with dual-path fusion and CMAC curve tracking, for the tracking task.

Pipeline (paper 000, 2.2): every frame (resized to ``image_size``) goes through :class:`.model.ImprovedDETR`
(person score, box, keypoints, query feature per query); persons scoring >= ``score_threshold`` are linked
across frames by OKS + Hungarian (:func:`bench.methods.pose_tracker.link_poses`); each track's query features
and keypoints go through :class:`.model.DualPathFusion` (refined keypoints, per-frame move); finally a CMAC
(:mod:`.cmac`) tracks every joint's curve over the track's frames (smoothing and filling missed frames).
Training: the DETR on frames sampled from the training videos (set loss with Eq. 6 + Hourglass intermediate
supervision), then the fusion model on the trained DETR's detections matched to ground truth. Offline: a track's
whole curve is used. torch is imported inside the methods only.

Kept as one module: the method class, its training loop and its tracking glue share one config and one checkpoint;
split, one method's behaviour would be spread over files.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from bench.core.cache import fit_path
from bench.core.files import atomic_write_bytes
from bench.methods.common import deterministic_torch, fit_cached, load_checkpoint, torch_bytes
from bench.methods.base import Method, Training, config_from_dict, config_hash
from bench.methods.detr_cmac.cmac import CurveCMAC
from bench.methods.pose_tracker import link_poses, stack_tracks
from bench.core.errors import ConfigError, MethodError
from bench.core.types import Episode, Prediction

__all__ = ["DETRCMAC", "DETRCMACConfig"]


@dataclass(frozen=True, slots=True)
class DETRCMACConfig:
    """Small by default (CPU, well under a minute); :meth:`full` is the paper-scale model (sizes the paper does
    not state are RT-DETR's and the stacked Hourglass's)."""

    image_size: tuple[int, int] = (128, 96)   # network input width, height in pixels (full: 640 x 480)
    channels: int = 24           # Hourglass width (full: 256)
    stacks: int = 2              # Hourglass modules, each with intermediate supervision (full: 4)
    depth: int = 2               # halvings per Hourglass (full: 4)
    d_model: int = 48            # transformer width (full: 256)
    heads: int = 4               # attention heads (full: 8)
    ffn: int = 96                # feed-forward width (full: 1024)
    enc_layers: int = 1          # AIFI layers (full: 1, RT-DETR)
    dec_layers: int = 2          # decoder layers (full: 6)
    queries: int = 8             # selected queries (full: 300)
    points: int = 2              # deformable sampling points per head and level (full: 4)
    steps: int = 120             # DETR optimisation steps (full: 72 epochs' worth)
    batch_size: int = 4          # (full: 16)
    lr: float = 4e-4             # AdamW (full: 1e-4)
    frames_per_video: int = 12   # consecutive training frames sampled per video (also the fusion window)
    fusion_channels: int = 32    # dual-path width (full: 256)
    fusion_blocks: int = 2       # lateral-fused stages (full: 4)
    fusion_kernel: int = 3       # time-step convolution kernel, frames
    fusion_steps: int = 40       # fusion optimisation steps (full: 2000)
    score_threshold: float = 0.5  # keep queries scoring at least this
    min_oks: float = 0.2         # linking threshold
    cmac_field: float = 8.0      # CMAC generalisation width, frames (quantum = field / tilings = 2 frames)
    cmac_tilings: int = 4
    cmac_epochs: int = 10

    def __post_init__(self) -> None:
        w, h = self.image_size
        if not (isinstance(w, int) and isinstance(h, int) and w >= 32 and h >= 32 and w % 16 == 0 and h % 16 == 0):
            raise ConfigError(f"DETRCMACConfig.image_size must be two ints >= 32 divisible by 16, got {self.image_size!r}")
        for name in ("channels", "stacks", "depth", "d_model", "heads", "ffn", "enc_layers", "dec_layers", "queries",
                     "points", "steps", "batch_size", "frames_per_video", "fusion_channels", "fusion_blocks",
                     "fusion_kernel", "fusion_steps", "cmac_tilings", "cmac_epochs"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                raise ConfigError(f"DETRCMACConfig.{name} must be an int >= 1, got {v!r}")
        if self.d_model % self.heads or self.d_model % 4:
            raise ConfigError(f"DETRCMACConfig.d_model ({self.d_model}) must be divisible by heads ({self.heads}) and 4")
        for name in ("lr", "cmac_field"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"DETRCMACConfig.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("score_threshold", "min_oks"):
            if not 0 <= getattr(self, name) < 1:
                raise ConfigError(f"DETRCMACConfig.{name} must be in [0, 1), got {getattr(self, name)!r}")

    @classmethod
    def zoo(cls, **overrides: Any) -> "DETRCMACConfig":
        """The model-zoo training run (``bench train detr-cmac dance-sim``): the small model trained far longer
        than a cell may, on a 32-frame window of each training video (not 12), then the fusion longer too."""
        return replace(cls(steps=4000, batch_size=8, frames_per_video=32, fusion_steps=400), **overrides)

    @classmethod
    def full(cls, **overrides: Any) -> "DETRCMACConfig":
        return replace(cls(image_size=(640, 480), channels=256, stacks=4, depth=4, d_model=256, heads=8, ffn=1024,
                           enc_layers=1, dec_layers=6, queries=300, points=4, steps=50000, batch_size=16, lr=1e-4,
                           frames_per_video=32, fusion_channels=256, fusion_blocks=4, fusion_steps=2000), **overrides)


def _torch_ctx():
    return deterministic_torch(1)


class _DETRTraining(Training):
    """The DETR's set-loss steps on frames sampled from the training videos (see :meth:`DETRCMAC.training`)."""

    def __init__(self, method: "DETRCMAC", train: Sequence[Episode], device: str):
        import torch

        self.m, self.device, c = method, device, method.config
        method.num_joints = train[0].skeleton.num_joints
        method.moves = sorted({str(m) for ep in train for m in ep.meta.get("frame_moves", ()) if m})
        self.windows = method._windows(train)
        self.imgs, self.tgts, self.sizes = [], [], []
        for ep, idx in self.windows:
            x, size = method._images(ep, idx)          # one decode per video
            self.imgs.append(x)
            self.sizes.append(size)
            self.tgts += [method._targets(ep, int(t), size) for t in idx]
        self.flat = torch.from_numpy(np.concatenate(self.imgs))
        self.hm_size = (c.image_size[1] // 4, c.image_size[0] // 4)
        self.total_steps, self.done, self.losses = c.steps, 0, []
        with self.context():
            torch.manual_seed(method.seed)
            self.gen = torch.Generator().manual_seed(method.seed)
            self.detr, self.fusion = method._build()
            self.detr.to(device)
            self.opt = torch.optim.AdamW(self.detr.parameters(), lr=c.lr, weight_decay=1e-4)
            self.detr.train()

    def context(self) -> Any:
        return _torch_ctx()

    def lr(self) -> float:
        return float(self.opt.param_groups[0]["lr"])

    def step(self) -> float:
        import torch

        from bench.methods.detr_cmac.losses import LossWeights, heatmap_loss, heatmap_targets, set_loss

        w = LossWeights()
        idx = torch.randint(0, len(self.flat), (self.m.config.batch_size,), generator=self.gen)
        batch = [self.tgts[int(i)] for i in idx]
        hm = heatmap_targets([t["kpts"] for t in batch], [t["vis"] for t in batch], self.hm_size)
        if self.device != "cpu":
            batch = [{k: (v.to(self.device) if isinstance(v, torch.Tensor) else v) for k, v in t.items()}
                     for t in batch]
        out = self.detr(self.flat[idx].to(self.device))
        loss = set_loss(out, batch, w) + w.heatmap * heatmap_loss(out["heatmaps"], hm.to(self.device))
        self.opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.detr.parameters(), 1.0)
        self.opt.step()
        self.losses.append(float(loss.detach()))
        self.done += 1
        return self.losses[-1]

    def state(self) -> dict[str, Any]:
        import torch

        return {"done": self.done, "losses": list(self.losses), "detr": self.detr.state_dict(),
                "opt": self.opt.state_dict(), "gen": self.gen.get_state(), "torch_rng": torch.get_rng_state()}

    def restore(self, state: Mapping[str, Any]) -> None:
        import torch

        self.detr.load_state_dict(state["detr"])
        self.opt.load_state_dict(state["opt"])
        self.gen.set_state(state["gen"])
        torch.set_rng_state(state["torch_rng"])
        self.done, self.losses = int(state["done"]), [float(v) for v in state["losses"]]

    def finish(self) -> None:
        m = self.m
        with self.context():
            self.detr.cpu().eval()
            m.losses, m._detr, m._fusion = list(self.losses), self.detr, self.fusion
            m._train_fusion(self.windows, self.imgs, self.sizes, self.tgts, self.gen)


def _fingerprint(episodes: Sequence[Episode]) -> str:
    h = hashlib.sha256()
    for ep in episodes:
        h.update(f"{ep.dataset}\0{ep.id}\0{ep.meta.get('annotation_file', '')}\0".encode())
        for arr in (ep.joints2d, ep.track_ids):
            if arr is not None:
                h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


class DETRCMAC(Method):
    """Improved DETR (Hourglass + cross-scale encoder + deformable decoder) with dual-path fusion and CMAC."""

    name = "detr-cmac"
    version = "1"
    exact_numerics = False   # trained by SGD
    seeded = True            # the seed sets its random initialisation and sampling
    tasks = ("tracking",)
    Config = DETRCMACConfig

    def __init__(self, config: DETRCMACConfig | None = None, *, seed: int = 0):
        super().__init__(config, seed=seed)
        self.use_cache = True
        self.losses: list[float] = []          # DETR loss per step
        self.fusion_losses: list[float] = []
        self.moves: list[str] = []
        self.num_joints = 0
        self.loaded_from_cache = False
        self._detr: Any = None
        self._fusion: Any = None

    # ------------------------------------------------------------------------------------------------ data
    def _images(self, ep: Episode, idx: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
        """``(N, 3, h, w)`` float RGB in [0, 1] of frames ``idx`` and the original (W, H)."""
        import cv2

        if ep.frames is None:
            raise MethodError(f"{self.name}: episode {ep.id!r} has no frames to read")
        frames = np.asarray(ep.frames())
        H, W = frames.shape[1:3]
        w, h = self.config.image_size
        out = np.stack([cv2.resize(frames[i], (w, h), interpolation=cv2.INTER_AREA)[..., ::-1] for i in idx])
        return np.ascontiguousarray(out.transpose(0, 3, 1, 2), dtype=np.float32) / 255.0, (W, H)

    @staticmethod
    def _targets(ep: Episode, t: int, size: tuple[int, int]) -> dict:
        import torch

        W, H = size
        j = ep.joints2d[t]
        vis = np.isfinite(j[..., :2]).all(-1) & (np.nan_to_num(j[..., 2]) > 0)
        keep = (ep.track_ids[t] >= 0) & vis.any(-1)
        xy = np.where(vis[..., None], j[..., :2], np.nan)[keep] / np.array([W, H])
        lo, hi = np.nanmin(xy, 1), np.nanmax(xy, 1)
        pad = 0.1 * (hi - lo) + 0.01
        lo, hi = np.clip(lo - pad, 0, 1), np.clip(hi + pad, 0, 1)
        boxes = np.concatenate([(lo + hi) / 2, hi - lo], 1)
        return {"boxes": torch.tensor(boxes, dtype=torch.float32), "kpts": torch.tensor(np.nan_to_num(xy), dtype=torch.float32),
                "vis": torch.tensor(vis[keep], dtype=torch.float32), "ids": ep.track_ids[t][keep]}

    def _windows(self, train: Sequence[Episode]) -> list[tuple[Episode, np.ndarray]]:
        rng = np.random.default_rng(self.seed)
        out = []
        for ep in train:
            T, n = ep.joints2d.shape[0], min(self.config.frames_per_video, ep.joints2d.shape[0])
            start = int(rng.integers(0, T - n + 1))
            out.append((ep, np.arange(start, start + n)))
        return out

    # -------------------------------------------------------------------------------------------- training
    def _build(self):
        from bench.methods.detr_cmac.model import DualPathFusion, ImprovedDETR

        c = self.config
        detr = ImprovedDETR(self.num_joints, channels=c.channels, stacks=c.stacks, depth=c.depth, d_model=c.d_model,
                            heads=c.heads, ffn=c.ffn, enc_layers=c.enc_layers, dec_layers=c.dec_layers,
                            queries=c.queries, points=c.points)
        fusion = DualPathFusion(c.d_model, self.num_joints, max(len(self.moves), 1), channels=c.fusion_channels,
                                blocks=c.fusion_blocks, kernel=c.fusion_kernel)
        return detr, fusion

    def _check_train(self, train: Sequence[Episode], task: str) -> None:
        if task not in self.tasks:
            raise ConfigError(f"{self.name} supports task 'tracking', got {task!r}")
        if not train:
            raise MethodError(f"{self.name}: fit needs training videos (use a split with a training part, e.g. "
                              f"random-80-20)")
        bad = [ep.id for ep in train if ep.joints2d is None or ep.track_ids is None or ep.frames is None]
        if bad:
            raise MethodError(f"{self.name}: training videos without frames, joints2d or track_ids: {bad[:3]}")

    def fit(self, train: Sequence[Episode], task: str) -> None:
        self._check_train(train, task)
        path = fit_path(self.name, config_hash(self), _fingerprint(train), self.seed)
        self.loaded_from_cache = fit_cached(self, path, lambda: self._train(train))

    def training(self, train: Sequence[Episode], task: str, device: str = "cpu") -> "_DETRTraining":
        """``fit``'s training as resumable steps (``bench train``): the DETR's steps, then in ``finish()`` the
        fusion model on the trained DETR's detections (a short second stage, run in one go)."""
        self._check_train(train, task)
        return _DETRTraining(self, train, device)

    def _train(self, train: Sequence[Episode]) -> None:
        run = self.training(train, "tracking")
        with run.context():
            while run.done < run.total_steps:
                run.step()
        run.finish()

    def _detect(self, x: np.ndarray, size: tuple[int, int]) -> list[dict]:
        """Per frame: kept queries' scores (N,), boxes (N, 4) px, keypoints (N, J, 2) px, feats (N, d)."""
        import torch

        W, H = size
        out = []
        with torch.no_grad():
            for s in range(0, len(x), 32):
                o = self._detr(torch.from_numpy(x[s:s + 32]))
                logits, boxes, kpts = o["layers"][-1]
                sc = logits.sigmoid().numpy()
                for b in range(len(sc)):
                    k = np.flatnonzero(sc[b] >= self.config.score_threshold)
                    k = k[np.argsort(-sc[b, k], kind="stable")]
                    out.append({"scores": sc[b, k], "boxes": boxes[b, k].numpy() * [W, H, W, H],
                                "kpts": kpts[b, k].numpy() * [W, H], "feats": o["feats"][b, k].numpy()})
        return out

    @staticmethod
    def _norm_pose(kpts: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Keypoints relative to their box: (p - centre) / size, flattened ``(N, 2J)``."""
        return ((kpts - boxes[:, None, :2]) / np.maximum(boxes[:, None, 2:], 1.0)).reshape(len(kpts), -1)

    def _train_fusion(self, windows, imgs, sizes, tgts, gen) -> None:
        """Fusion training data: per window and GT person, the DETR detection matched to it in each frame."""
        import torch
        from scipy.optimize import linear_sum_assignment
        from torch.nn import functional as F

        from bench.methods.detr_cmac.losses import LossWeights
        from bench.geometry.boxes import box_iou_xywh

        c, lw = self.config, LossWeights()
        feats, poses, targets, masks, labels = [], [], [], [], []
        move_idx = {m: i for i, m in enumerate(self.moves)}
        k = 0
        for (ep, idx), x, (W, H) in zip(windows, imgs, sizes):
            dets = self._detect(x, (W, H))
            per_id: dict[int, list] = {}
            for f, t in enumerate(idx):
                tg, d = tgts[k], dets[f]
                k += 1
                gb = tg["boxes"].numpy() * [W, H, W, H]
                if len(d["scores"]) == 0 or len(gb) == 0:
                    continue
                gxywh = np.concatenate([gb[:, :2] - gb[:, 2:] / 2, gb[:, 2:]], 1)
                dxywh = np.concatenate([d["boxes"][:, :2] - d["boxes"][:, 2:] / 2, d["boxes"][:, 2:]], 1)
                iou = box_iou_xywh(gxywh, np.maximum(dxywh, 0))
                for r, cc in zip(*linear_sum_assignment(-iou)):
                    if iou[r, cc] < 0.3:
                        continue
                    gt_xy = tg["kpts"].numpy()[r] * [W, H]
                    box = d["boxes"][cc:cc + 1]
                    per_id.setdefault(int(tg["ids"][r]), []).append(
                        (f, d["feats"][cc], self._norm_pose(d["kpts"][cc:cc + 1], box)[0],
                         self._norm_pose(gt_xy[None], box)[0], np.repeat(tg["vis"].numpy()[r], 2),
                         move_idx.get(str(ep.meta.get("frame_moves", [""] * (t + 1))[t]), -1)))
            n = len(idx)
            for rows in per_id.values():
                fe, po, ta, ma, la = (np.zeros((n, c.d_model)), np.zeros((n, 2 * self.num_joints)),
                                      np.zeros((n, 2 * self.num_joints)), np.zeros((n, 2 * self.num_joints)),
                                      np.full(n, -1))
                for f, a, b, g, v, m in rows:
                    fe[f], po[f], ta[f], ma[f], la[f] = a, b, g, v, m
                feats.append(fe), poses.append(po), targets.append(ta), masks.append(ma), labels.append(la)
        self.fusion_losses = []
        if not feats:
            return
        tensors = [torch.tensor(np.stack(a), dtype=torch.float32) for a in (feats, poses, targets, masks)]
        lab = torch.tensor(np.stack(labels), dtype=torch.long)
        opt = torch.optim.AdamW(self._fusion.parameters(), lr=1e-3)
        self._fusion.train()
        for _ in range(c.fusion_steps):
            i = torch.randint(0, len(lab), (min(8, len(lab)),), generator=gen)
            fe, po, ta, ma = (t[i] for t in tensors)
            res, logits = self._fusion(fe, po)
            pose_loss = ((po + res - ta).abs() * ma).sum() / ma.sum().clamp(min=1)
            move_loss = (F.cross_entropy(logits.reshape(-1, logits.shape[-1]), lab[i].reshape(-1), ignore_index=-1)
                         if (lab[i] >= 0).any() else logits.sum() * 0)
            loss = lw.pose_path * pose_loss + lw.rgb_path * move_loss
            opt.zero_grad()
            loss.backward()
            opt.step()
            self.fusion_losses.append(float(loss.detach()))
        self._fusion.eval()

    # ------------------------------------------------------------------------------------------- inference
    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        import torch

        if self._detr is None:
            raise MethodError(f"{self.name}: predict called before fit (or load)")
        out = []
        cmac = CurveCMAC(field_frames=self.config.cmac_field, tilings=self.config.cmac_tilings,
                         beta=0.2, epochs=self.config.cmac_epochs)
        with _torch_ctx():
            for ep in episodes:
                if ep.skeleton.num_joints != self.num_joints:
                    raise MethodError(f"{self.name}: episode {ep.id!r} has {ep.skeleton.num_joints} joints, the "
                                      f"model was trained on {self.num_joints}")
                T = ep.num_frames or len(ep.frames())
                x, size = self._images(ep, np.arange(T))
                dets = self._detect(x, size)
                sig = None if ep.skeleton.sigmas is None else np.asarray(ep.skeleton.sigmas)
                ids = link_poses([d["kpts"] for d in dets], sig, min_oks=self.config.min_oks)
                J = self.num_joints
                tracks: dict[int, list[tuple[int, int]]] = {}
                for t, ii in enumerate(ids):
                    for n, i in enumerate(ii.tolist()):
                        tracks.setdefault(i, []).append((t, n))
                per_frame = [[] for _ in range(T)]
                move_votes: Counter = Counter()
                for tid, members in sorted(tracks.items()):
                    fr = np.array([t for t, _ in members])
                    fe = np.stack([dets[t]["feats"][n] for t, n in members])
                    bx = np.stack([dets[t]["boxes"][n] for t, n in members])
                    kp = np.stack([dets[t]["kpts"][n] for t, n in members])
                    sc = np.array([dets[t]["scores"][n] for t, n in members])
                    po = self._norm_pose(kp, bx)
                    with torch.no_grad():
                        res, logits = self._fusion(torch.tensor(fe[None], dtype=torch.float32),
                                                   torch.tensor(po[None], dtype=torch.float32))
                    refined = (po + res[0].numpy()).reshape(-1, J, 2) * np.maximum(bx[:, None, 2:], 1) + bx[:, None, :2]
                    if self.moves:
                        move_votes.update(self.moves[int(m)] for m in logits[0].argmax(-1).numpy())
                    span = np.arange(fr[0], fr[-1] + 1)
                    curve = cmac.smooth(fr, refined.reshape(len(fr), -1), span, weights=sc,
                                        seed=self.seed).reshape(len(span), J, 2)
                    s_full = np.interp(span, fr, sc)
                    for k, t in enumerate(span):
                        per_frame[t].append((tid, np.concatenate([curve[k], np.full((J, 1), s_full[k])], 1)))
                poses = [np.stack([p for _, p in f]) if f else np.zeros((0, J, 3)) for f in per_frame]
                tids = [np.array([i for i, _ in f], dtype=np.int64) for f in per_frame]
                j2d, tid = stack_tracks(poses, tids, J)
                label = move_votes.most_common(1)[0][0] if move_votes else None
                out.append(Prediction(ep.id, joints2d=j2d, track_ids=tid, label=label))
        return out

    def latency_step(self, episode: Episode):
        """One frame through the DETR at batch 1 (the per-frame cost; linking and CMAC are offline)."""
        import torch

        if self._detr is None:
            raise MethodError(f"{self.name}: latency_step called before fit (or load)")
        x, _ = self._images(episode, np.array([0]))
        t = torch.from_numpy(x)

        def step():
            with torch.no_grad(), _torch_ctx():
                return self._detr(t)
        return step

    def torch_model(self):
        if self._detr is None:
            self.num_joints = self.num_joints or 17
            self._detr, self._fusion = self._build()
            self._detr.eval()
        w, h = self.config.image_size
        return self._detr, (1, 3, h, w)

    # ----------------------------------------------------------------------------------------- checkpoints
    def checkpoint_bytes(self) -> bytes:
        """What :meth:`save` writes (and the checkpoint cache holds)."""
        if self._detr is None:
            raise MethodError(f"{self.name}: nothing to save before fit")
        return torch_bytes({"config": asdict(self.config), "seed": self.seed, "version": self.version,
                            "moves": self.moves, "joints": self.num_joints, "losses": self.losses,
                            "fusion_losses": self.fusion_losses, "detr": self._detr.state_dict(),
                            "fusion": self._fusion.state_dict()})

    def save(self, path: Path) -> None:
        atomic_write_bytes(Path(path), self.checkpoint_bytes())

    def load(self, path: Path) -> None:
        blob = load_checkpoint(path, self.name, self.version)
        cfg = dict(blob["config"])
        cfg["image_size"] = tuple(cfg["image_size"])
        self.config = config_from_dict(DETRCMACConfig, cfg)
        self.seed, self.moves, self.num_joints = int(blob["seed"]), list(blob["moves"]), int(blob["joints"])
        self.losses, self.fusion_losses = list(blob["losses"]), list(blob["fusion_losses"])
        self._detr, self._fusion = self._build()
        self._detr.load_state_dict(blob["detr"])
        self._fusion.load_state_dict(blob["fusion"])
        self._detr.eval()
        self._fusion.eval()
