"""Top-down training and inference shared by HRNet-W32 and MC-HRNet-AM (HRNet's protocol, Sun et al. 2019 §4.1).

Training samples are ground-truth person boxes: the box is grown to the input's aspect ratio and by 1.25
(``box_padding``), warped to the input size, and the network regresses Gaussian heatmaps at input / 4 under
the target-weighted MSE of HRNet's ``JointsMSELoss`` (``0.5 · mean((w·(ŷ − y))²)``). Augmentation as HRNet's
config: random scale ±35 %, rotation ±45° (with probability 0.6) and horizontal flip with left/right joint
swap. Adam, learning rate 1e-3 dropped x0.1 at 170 and 200 of 210 epochs. Test time is flip-free: one crop
per box, decoded with DARK (see :mod:`.heatmaps`) and mapped back into the image.

To keep memory bounded, each training sample is stored once as a *context crop*: the padded box region
enlarged by ``_CONTEXT`` around its centre, at ``_CONTEXT`` x the input size; augmentations are warps of that
crop (black outside, as a box crossing the image edge is in HRNet).

Frames are read as ``Episode.frames`` promises (BGR uint8) and fed to the network as ImageNet-normalised RGB.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from bench.methods.base import Training
from bench.methods.common import deterministic_torch
from bench.methods.hrnet.heatmaps import (apply_affine, box_center_size, crop_affine, dark_kernel, decode,
                                            encode, invert_affine, warp)
from bench.datasets.frames import iter_frames
from bench.core.errors import MethodError
from bench.core.types import Episode

__all__ = ["Samples", "collect_samples", "make_batch", "HeatmapTraining", "predict_episode", "torch_context",
           "training_fingerprint", "STRIDE"]

STRIDE = 4                      # heatmaps at input / 4
_CONTEXT = 1.5                  # context crop: 1.5 x the padded box (room for +35 % scale and rotation)
_MEAN = np.array([0.485, 0.456, 0.406], np.float32)   # ImageNet RGB statistics (HRNet's normalisation)
_STD = np.array([0.229, 0.224, 0.225], np.float32)


# ------------------------------------------------------------------------------------------------ samples
@dataclass(frozen=True, slots=True, eq=False)
class Samples:
    """Training crops of ground-truth persons."""

    crops: np.ndarray        # (N, Hc, Wc, 3) uint8 BGR context crops
    joints: np.ndarray       # (N, J, 2) pixels in context-crop coordinates
    visible: np.ndarray      # (N, J) float, 1 where the joint is labelled (visibility > 0)
    flip_pairs: tuple[tuple[int, int], ...]


def _valid_box(box: np.ndarray) -> bool:
    return bool(np.isfinite(box).all() and box[2] > 1 and box[3] > 1)


def collect_samples(episodes: Sequence[Episode], input_wh: tuple[int, int], padding: float,
                    max_crops: int) -> Samples:
    """Every (frame, person) with a box and a labelled joint, subsampled evenly to ``max_crops`` (0: all)."""
    wanted: list[tuple[int, int, int]] = []
    for e, ep in enumerate(episodes):
        if ep.joints2d is None or ep.boxes is None or ep.frames is None:
            raise MethodError(f"episode {ep.id!r}: keypoints2d training needs joints2d, boxes and frames")
        for t in range(ep.joints2d.shape[0]):
            for p in range(ep.joints2d.shape[1]):
                if _valid_box(ep.boxes[t, p]) and (ep.joints2d[t, p, :, 2] > 0).any():
                    wanted.append((e, t, p))
    if not wanted:
        raise MethodError("no training person has a box and a labelled joint")
    if max_crops and len(wanted) > max_crops:
        keep = np.unique(np.linspace(0, len(wanted) - 1, max_crops).round().astype(int))
        wanted = [wanted[i] for i in keep]
    W, H = input_wh
    cw, ch = int(round(W * _CONTEXT)), int(round(H * _CONTEXT))
    crops, joints, vis = [], [], []
    by_episode: dict[int, dict[int, list[int]]] = {}
    for e, t, p in wanted:
        by_episode.setdefault(e, {}).setdefault(t, []).append(p)
    for e, frames_wanted in by_episode.items():
        ep = episodes[e]
        for t, img in enumerate(iter_frames(ep.frames, f"episode {ep.id!r} frames")):
            for p in frames_wanted.get(t, ()):
                center, size = box_center_size(ep.boxes[t, p], W / H, padding)
                A = crop_affine(center, size * _CONTEXT, (cw, ch))
                crops.append(warp(img, A, (cw, ch)))
                joints.append(apply_affine(A, ep.joints2d[t, p, :, :2]))
                vis.append((ep.joints2d[t, p, :, 2] > 0).astype(np.float32))
            if t >= max(frames_wanted):
                break
    return Samples(np.stack(crops), np.stack(joints), np.stack(vis), tuple(episodes[0].skeleton.flip_pairs))


def to_input(crops_bgr: np.ndarray) -> np.ndarray:
    """``(N, H, W, 3)`` uint8 BGR → ``(N, 3, H, W)`` float32 normalised RGB."""
    rgb = crops_bgr[..., ::-1].astype(np.float32) / 255.0
    return np.ascontiguousarray(((rgb - _MEAN) / _STD).transpose(0, 3, 1, 2))


def make_batch(s: Samples, idx: np.ndarray, rng: np.random.Generator, cfg: Any) -> tuple[np.ndarray, ...]:
    """Augmented inputs ``(B, 3, H, W)``, target heatmaps ``(B, J, H/4, W/4)`` and weights ``(B, J)``."""
    W, H = cfg.input_width, cfg.input_height
    hw = (H // STRIDE, W // STRIDE)
    ch, cw = s.crops.shape[1:3]
    centre = np.array([(cw - 1) * 0.5, (ch - 1) * 0.5])
    imgs, pts, vis = [], [], []
    for i in idx:
        scale = float(np.clip(rng.normal() * cfg.scale_aug + 1, 1 - cfg.scale_aug, 1 + cfg.scale_aug))
        rot = float(np.clip(rng.normal() * cfg.rotation_aug, -2 * cfg.rotation_aug, 2 * cfg.rotation_aug)) \
            if rng.random() <= 0.6 else 0.0
        flip = cfg.flip_aug and rng.random() <= 0.5
        size = np.array([W, H], float) * scale      # the padded box spans W x H pixels of the context crop
        A = crop_affine(centre, size, (W, H), rot)
        Ah = crop_affine(centre, size, (W, H), rot, stride=STRIDE)
        j, v = s.joints[i].copy(), s.visible[i].copy()
        if flip:
            A = np.array([[-1.0, 0, W - 1], [0, 1, 0]]) @ np.vstack([A, [0, 0, 1]])
            Ah = np.array([[-1.0, 0, hw[1] - 1], [0, 1, 0]]) @ np.vstack([Ah, [0, 0, 1]])
            for a, b in s.flip_pairs:
                j[[a, b]], v[[a, b]] = j[[b, a]], v[[b, a]]
        imgs.append(warp(s.crops[i], A, (W, H)))
        pts.append(apply_affine(Ah, j))
        vis.append(v)
    maps, weight = encode(np.stack(pts), np.stack(vis), hw, cfg.sigma)
    return to_input(np.stack(imgs)), maps, weight


# ----------------------------------------------------------------------------------------------- training
torch_context = deterministic_torch    # deterministic algorithms on a fixed number of intra-op threads


class HeatmapTraining(Training):
    """Adam on the target-weighted heatmap MSE, one step at a time (resumable: :class:`bench.methods.base.Training`).

    ``on_finish(net, losses)`` receives the trained network (in eval mode, on the CPU) after the last step.
    """

    def __init__(self, net: Any, s: Samples, cfg: Any, seed: int, device: str = "cpu",
                 on_finish: Callable[[Any, list[float]], None] | None = None):
        import torch

        self.net, self.samples, self.cfg, self.device, self.on_finish = net.to(device), s, cfg, device, on_finish
        n = len(s.crops)
        self.total_steps = cfg.epochs * -(-n // cfg.batch_size) if cfg.epochs > 0 else cfg.steps
        self.rng = np.random.default_rng(seed)
        torch.manual_seed(seed)
        self.opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
        milestones = sorted({int(round(f * self.total_steps)) for f in cfg.lr_drops})
        self.sched = torch.optim.lr_scheduler.MultiStepLR(self.opt, milestones, gamma=0.1)
        self.losses: list[float] = []
        self.order = self.rng.permutation(n)
        self.pos = 0
        self.done = 0
        net.train()

    def context(self) -> Any:
        return torch_context(self.cfg.threads)

    def lr(self) -> float:
        return float(self.opt.param_groups[0]["lr"])

    def step(self) -> float:
        import torch

        cfg, n = self.cfg, len(self.samples.crops)
        if self.pos + cfg.batch_size > n:              # next epoch: reshuffle, drop the ragged tail
            self.order, self.pos = self.rng.permutation(n), 0
        idx = self.order[self.pos:self.pos + cfg.batch_size]
        self.pos += cfg.batch_size
        x, y, w = (torch.from_numpy(a).to(self.device) for a in make_batch(self.samples, idx, self.rng, cfg))
        out = self.net(x)
        wt = w[:, :, None, None]
        loss = 0.5 * torch.mean((out * wt - y * wt) ** 2)   # JointsMSELoss(use_target_weight=True)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.sched.step()
        self.losses.append(float(loss.detach()))
        self.done += 1
        return self.losses[-1]

    def state(self) -> dict[str, Any]:
        import torch

        return {"done": self.done, "pos": self.pos, "losses": list(self.losses), "net": self.net.state_dict(),
                "opt": self.opt.state_dict(), "sched": self.sched.state_dict(),
                "order": torch.from_numpy(np.asarray(self.order, np.int64)),
                "rng": json.dumps(self.rng.bit_generator.state), "torch_rng": torch.get_rng_state()}

    def restore(self, state: Mapping[str, Any]) -> None:
        import torch

        self.net.load_state_dict(state["net"])
        self.opt.load_state_dict(state["opt"])
        self.sched.load_state_dict(state["sched"])
        self.order = state["order"].numpy().copy()
        self.rng.bit_generator.state = json.loads(state["rng"])
        torch.set_rng_state(state["torch_rng"])
        self.done, self.pos, self.losses = int(state["done"]), int(state["pos"]), [float(v) for v in state["losses"]]

    def finish(self) -> None:
        net = self.net.cpu().eval()
        if self.on_finish is not None:
            self.on_finish(net, list(self.losses))


# ---------------------------------------------------------------------------------------------- inference
def _forward(net: Any, crops: list[np.ndarray]) -> np.ndarray:
    import torch

    with torch.no_grad():
        return net(torch.from_numpy(to_input(np.stack(crops)))).numpy()


def predict_episode(net: Any, ep: Episode, cfg: Any, batch: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """``joints2d (T, P, J, 3)`` x, y pixels and heatmap peak score, and person scores ``(T, P)``.

    One crop per ground-truth box; a person without a box gets NaN joints and score 0. The person score is
    HRNet's rescoring with a box score of 1: the mean peak value of the joints whose peak exceeds 0.2.
    """
    if ep.boxes is None or ep.frames is None:
        raise MethodError(f"episode {ep.id!r}: keypoints2d needs frames and ground-truth boxes")
    T, P = ep.boxes.shape[:2]
    J = cfg.joints
    W, H = cfg.input_width, cfg.input_height
    out = np.full((T, P, J, 3), np.nan)
    scores = np.zeros((T, P))
    pending: list[tuple[int, int, np.ndarray, np.ndarray]] = []   # (t, p, inverse heatmap affine, crop)

    def flush() -> None:
        if not pending:
            return
        maps = _forward(net, [c for *_, c in pending])
        coords, peak = decode(maps, dark=cfg.dark, blur=dark_kernel(cfg.sigma))
        for (t, p, inv, _), xy, pk in zip(pending, coords, peak):
            out[t, p, :, :2] = apply_affine(inv, xy)
            out[t, p, :, 2] = pk
            good = pk > 0.2
            scores[t, p] = float(pk[good].mean()) if good.any() else 0.0
        pending.clear()

    for t, img in enumerate(iter_frames(ep.frames, f"episode {ep.id!r} frames")):
        if t >= T:
            break
        for p in range(P):
            if not _valid_box(ep.boxes[t, p]):
                continue
            center, size = box_center_size(ep.boxes[t, p], W / H, cfg.box_padding)
            crop = warp(img, crop_affine(center, size, (W, H)), (W, H))
            pending.append((t, p, invert_affine(crop_affine(center, size, (W, H), stride=STRIDE)), crop))
            if len(pending) >= batch:
                flush()
    flush()
    return out, scores


# -------------------------------------------------------------------------------------------- checkpoints
def training_fingerprint(episodes: Sequence[Episode]) -> str:
    """16 hex digits over each training episode's dataset, id, layout, and joints2d / boxes bytes, in order."""
    h = hashlib.sha256()
    for ep in episodes:
        h.update(f"{ep.dataset}\0{ep.id}\0{ep.skeleton.name}\0".encode())
        for arr in (ep.joints2d, ep.boxes):
            if arr is not None:
                a = np.ascontiguousarray(arr, dtype=np.float64)
                h.update(str(a.shape).encode())
                h.update(a.tobytes())
    return h.hexdigest()[:16]
