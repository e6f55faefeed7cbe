"""Losses of the improved DETR (paper 000, 2.2): the IoU-aware classification loss of Eq. 6 and the set loss.

Eq. 6: ``Loss = -sum_i alpha (1 - S_i)^gamma IoU(P_i, G_i) CE(S_i, y_i)``. Read as an IoU-weighted focal loss
(the exponent printed "Y" is the focal gamma; the leading minus would make a positive CE negative and is taken as
the log inside CE): a query matched to a ground-truth box is pushed towards "person" with weight
``alpha (1 - S)^gamma IoU``, so well-localised matches dominate — the intent of RT-DETR's IoU-aware query
selection. Eq. 6 has no term for unmatched queries (their IoU is 0); without one nothing pushes their scores
down, so they take the focal loss's negative term ``(1 - alpha) S^gamma CE(S, 0)``.

The set loss is DETR's: a Hungarian one-to-one matching per image on ``w_cls * cost_cls + w_l1 * L1(box) +
w_giou * (-GIoU) + w_kpt * L1(keypoints)``, then Eq. 6 + L1 + GIoU + keypoint L1 on the matches, on every decoder
layer (auxiliary losses) and on the encoder's selected queries; and the Hourglass intermediate supervision (MSE of
each module's heatmaps to Gaussian keypoint heatmaps).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from scipy.optimize import linear_sum_assignment
from torch.nn import functional as F

__all__ = ["LossWeights", "box_cxcywh_to_xyxy", "generalized_iou", "iou_aware_cls_loss", "hungarian_match",
           "set_loss", "heatmap_targets", "heatmap_loss"]


@dataclass(frozen=True, slots=True)
class LossWeights:
    cls: float = 1.0
    l1: float = 5.0
    giou: float = 2.0
    kpt: float = 5.0
    heatmap: float = 1.0
    pose_path: float = 1.0
    rgb_path: float = 0.5
    alpha: float = 0.75      # RT-DETR's VFL alpha (positives are few; Eq. 6's alpha)
    gamma: float = 2.0


def box_cxcywh_to_xyxy(b: torch.Tensor) -> torch.Tensor:
    cx, cy, w, h = b.unbind(-1)
    return torch.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], -1)


def generalized_iou(a: torch.Tensor, b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Pairwise IoU and GIoU of xyxy boxes ``(N, 4) x (M, 4) -> (N, M)``."""
    area_a = (a[:, 2] - a[:, 0]).clamp(min=0) * (a[:, 3] - a[:, 1]).clamp(min=0)
    area_b = (b[:, 2] - b[:, 0]).clamp(min=0) * (b[:, 3] - b[:, 1]).clamp(min=0)
    lt, rb = torch.max(a[:, None, :2], b[None, :, :2]), torch.min(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    union = area_a[:, None] + area_b[None] - inter
    iou = inter / union.clamp(min=1e-9)
    lt2, rb2 = torch.min(a[:, None, :2], b[None, :, :2]), torch.max(a[:, None, 2:], b[None, :, 2:])
    hull = (rb2 - lt2).clamp(min=0).prod(-1)
    return iou, iou - (hull - union) / hull.clamp(min=1e-9)


def iou_aware_cls_loss(logits: torch.Tensor, pos: torch.Tensor, iou: torch.Tensor, w: LossWeights) -> torch.Tensor:
    """Eq. 6 over ``(N,)`` query logits; ``pos`` bool matched, ``iou`` their IoU with the matched box (0 else)."""
    s = logits.sigmoid()
    ce_pos = F.binary_cross_entropy_with_logits(logits, torch.ones_like(logits), reduction="none")
    ce_neg = F.binary_cross_entropy_with_logits(logits, torch.zeros_like(logits), reduction="none")
    loss_pos = w.alpha * (1 - s) ** w.gamma * iou.detach() * ce_pos
    loss_neg = (1 - w.alpha) * s ** w.gamma * ce_neg
    return torch.where(pos, loss_pos, loss_neg).sum()


@torch.no_grad()
def hungarian_match(logits, boxes, kpts, tgt_boxes, tgt_kpts, tgt_vis, w: LossWeights):
    """One image: ``(Q,)``, ``(Q, 4)``, ``(Q, J, 2)`` vs ``(G, 4)``, ``(G, J, 2)``, ``(G, J)`` -> (rows, cols)."""
    if len(tgt_boxes) == 0:
        return torch.zeros(0, dtype=torch.long), torch.zeros(0, dtype=torch.long)
    s = logits.sigmoid()
    cost_cls = ((1 - w.alpha) * s ** w.gamma * -(1 - s + 1e-8).log()
                - w.alpha * (1 - s) ** w.gamma * -(s + 1e-8).log())[:, None]
    cost_l1 = torch.cdist(boxes, tgt_boxes, p=1)
    _, giou = generalized_iou(box_cxcywh_to_xyxy(boxes), box_cxcywh_to_xyxy(tgt_boxes))
    d = (kpts[:, None] - tgt_kpts[None]).abs().sum(-1)                      # (Q, G, J)
    cost_k = (d * tgt_vis[None]).sum(-1) / tgt_vis.sum(-1).clamp(min=1)[None]
    c = w.cls * cost_cls + w.l1 * cost_l1 - w.giou * giou + w.kpt * cost_k
    r, k = linear_sum_assignment(c.numpy())
    return torch.as_tensor(r, dtype=torch.long), torch.as_tensor(k, dtype=torch.long)


def _layer_loss(logits, boxes, kpts, targets, w: LossWeights) -> torch.Tensor:
    total = logits.new_zeros(())
    n_gt = max(sum(len(t["boxes"]) for t in targets), 1)
    for b, t in enumerate(targets):
        r, c = hungarian_match(logits[b], boxes[b], kpts[b], t["boxes"], t["kpts"], t["vis"], w)
        pos = torch.zeros_like(logits[b], dtype=torch.bool)
        iou_all = torch.zeros_like(logits[b])
        if len(r):
            iou, giou = generalized_iou(box_cxcywh_to_xyxy(boxes[b, r]), box_cxcywh_to_xyxy(t["boxes"][c]))
            iou, giou = iou.diagonal(), giou.diagonal()
            pos[r] = True
            iou_all = iou_all.index_put((r,), iou)
            vis = t["vis"][c]
            total = total + w.l1 * (boxes[b, r] - t["boxes"][c]).abs().sum() / n_gt
            total = total + w.giou * (1 - giou).sum() / n_gt
            total = total + w.kpt * ((kpts[b, r] - t["kpts"][c]).abs().sum(-1) * vis).sum() / vis.sum().clamp(min=1)
        total = total + w.cls * iou_aware_cls_loss(logits[b], pos, iou_all, w) / n_gt
    return total


def set_loss(out: dict, targets: list[dict], w: LossWeights) -> torch.Tensor:
    """Sum over decoder layers (auxiliary losses) and the encoder's selected queries."""
    total = _layer_loss(out["enc_logits"], out["enc_boxes"], out["enc_kpts"], targets, w)
    for logits, boxes, kpts in out["layers"]:
        total = total + _layer_loss(logits, boxes, kpts, targets, w)
    return total


def heatmap_targets(kpts: list[torch.Tensor], vis: list[torch.Tensor], size: tuple[int, int], sigma: float = 1.0):
    """Gaussian heatmaps ``(B, J, h, w)`` of every person's normalised joints (max over persons)."""
    h, w = size
    ys, xs = torch.arange(h, dtype=torch.float32)[:, None], torch.arange(w, dtype=torch.float32)[None]
    J = kpts[0].shape[1] if len(kpts) and kpts[0].ndim == 3 else 1
    out = torch.zeros(len(kpts), J, h, w)
    for b, (k, v) in enumerate(zip(kpts, vis)):
        for p in range(len(k)):
            g = torch.exp(-((xs[None] - k[p, :, 0, None, None] * w + 0.5) ** 2 +
                            (ys[None] - k[p, :, 1, None, None] * h + 0.5) ** 2) / (2 * sigma ** 2))
            out[b] = torch.maximum(out[b], g * v[p][:, None, None])
    return out


def heatmap_loss(heatmaps: list[torch.Tensor], target: torch.Tensor) -> torch.Tensor:
    """Intermediate supervision: mean over Hourglass modules of the heatmap MSE (Newell et al.)."""
    return sum(F.mse_loss(h, target, reduction="mean") for h in heatmaps) / len(heatmaps) * 100.0
