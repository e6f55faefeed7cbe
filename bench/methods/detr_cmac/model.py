"""The improved DETR of paper 000 (2.2, Figure 4) and the dual-path RGB + pose fusion by time-step convolution.

:class:`ImprovedDETR`: pre-convolution + Hourglass modules (:mod:`.backbone`) -> cross-scale encoder
(:mod:`.encoder`) -> IoU-aware query selection (the top-K encoder tokens by class score give the initial
reference boxes and content, as RT-DETR) -> decoder layers of query self-attention, multi-scale deformable
cross-attention (Eq. 7) and an FFN, each refining the boxes and predicting per query a person score, a box
(normalised cx, cy, w, h) and the keypoints (normalised image coordinates, as offsets from the box centre in
box units). Denoising queries ("feed the denoised samples") are not implemented: they only speed convergence.

:class:`DualPathFusion`: per track, an RGB (modal information) path over the decoder's query features and a
pose path over the keypoints, each a stack of temporal convolutions; after every stage the two are concatenated
in the channel dimension, fused by a time-step convolution (kernel along time) and restored to the path's
channel count by a 1x1 convolution, and the result is added to both paths (bidirectional lateral connection).
Each path has its own loss: the pose path regresses the keypoints (residual to the detection), the RGB path
classifies the move of every frame.
"""

from __future__ import annotations

import torch
from torch import nn

from bench.methods.detr_cmac.backbone import HourglassBackbone
from bench.methods.detr_cmac.encoder import CrossScaleEncoder, MSDeformAttn

__all__ = ["ImprovedDETR", "DualPathFusion"]


def _inv_sigmoid(x: torch.Tensor) -> torch.Tensor:
    x = x.clamp(1e-4, 1 - 1e-4)
    return torch.log(x / (1 - x))


def _mlp(din: int, dh: int, dout: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(din, dh), nn.ReLU(), nn.Linear(dh, dh), nn.ReLU(), nn.Linear(dh, dout))


class DecoderLayer(nn.Module):
    def __init__(self, d: int, heads: int, ffn: int, levels: int, points: int):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d, heads, batch_first=True)
        self.cross = MSDeformAttn(d, heads, levels, points)
        self.ffn = nn.Sequential(nn.Linear(d, ffn), nn.ReLU(), nn.Linear(ffn, d))
        self.n1, self.n2, self.n3 = nn.LayerNorm(d), nn.LayerNorm(d), nn.LayerNorm(d)

    def forward(self, x, pos, ref, maps):
        q = x + pos
        x = self.n1(x + self.self_attn(q, q, x, need_weights=False)[0])
        x = self.n2(x + self.cross(x + pos, ref, maps))
        return self.n3(x + self.ffn(x))


class ImprovedDETR(nn.Module):
    def __init__(self, joints: int, *, channels: int, stacks: int, depth: int, d_model: int, heads: int, ffn: int,
                 enc_layers: int, dec_layers: int, queries: int, points: int):
        super().__init__()
        self.joints, self.queries = joints, queries
        self.backbone = HourglassBackbone(channels, stacks, depth, joints, d_model)
        self.encoder = CrossScaleEncoder(d_model, heads, ffn, enc_layers)
        self.level_embed = nn.Parameter(torch.zeros(3, d_model))
        self.enc_proj = nn.Sequential(nn.Linear(d_model, d_model), nn.LayerNorm(d_model))
        self.enc_cls, self.enc_box = nn.Linear(d_model, 1), _mlp(d_model, d_model, 4)
        self.enc_kpt = _mlp(d_model, d_model, 2 * joints)
        self.query_pos = _mlp(4, 2 * d_model, d_model)
        self.layers = nn.ModuleList(DecoderLayer(d_model, heads, ffn, 3, points) for _ in range(dec_layers))
        self.cls = nn.ModuleList(nn.Linear(d_model, 1) for _ in range(dec_layers))
        self.box = nn.ModuleList(_mlp(d_model, d_model, 4) for _ in range(dec_layers))
        self.kpt = nn.ModuleList(_mlp(d_model, d_model, 2 * joints) for _ in range(dec_layers))
        for head in (self.enc_cls, *self.cls):
            nn.init.constant_(head.bias, -4.6)          # prior person probability 0.01 (focal-loss init)
        for mlp in (*self.box, *self.kpt, self.enc_kpt):
            nn.init.zeros_(mlp[-1].weight)
            nn.init.zeros_(mlp[-1].bias)

    def _anchors(self, maps):
        """Per token an anchor box centred on its cell, 0.05 x 2^level wide (RT-DETR), inverse-sigmoid."""
        out = []
        for lvl, m in enumerate(maps):
            h, w = m.shape[-2:]
            y, x = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
            c = torch.stack([(x.flatten() + 0.5) / w, (y.flatten() + 0.5) / h], -1)
            out.append(torch.cat([c, torch.full_like(c, 0.05 * 2 ** lvl)], -1))
        return _inv_sigmoid(torch.cat(out))

    def _kpts(self, head_out, box):
        off = head_out.view(*head_out.shape[:-1], self.joints, 2)
        return box[..., None, :2] + off * box[..., None, 2:]

    def forward(self, img: torch.Tensor) -> dict:
        feats, heatmaps = self.backbone(img)
        maps = self.encoder(feats)
        tokens = torch.cat([m.flatten(2).transpose(1, 2) + self.level_embed[i] for i, m in enumerate(maps)], 1)
        mem = self.enc_proj(tokens)
        enc_logits = self.enc_cls(mem)[..., 0]                              # (B, N)
        enc_box_u = self.enc_box(mem) + self._anchors(maps).to(mem)
        k = min(self.queries, mem.shape[1])
        top = enc_logits.topk(k, dim=1).indices                              # IoU-aware query selection
        gather = lambda t: torch.gather(t, 1, top[..., None].expand(-1, -1, t.shape[-1]))  # noqa: E731
        x = gather(mem).detach()
        ref_u = gather(enc_box_u)
        enc_boxes = ref_u.sigmoid()
        out = {"heatmaps": heatmaps, "enc_logits": torch.gather(enc_logits, 1, top), "enc_boxes": enc_boxes,
               "enc_kpts": self._kpts(gather(self.enc_kpt(mem)), enc_boxes), "layers": []}
        ref_u = ref_u.detach()
        for i, layer in enumerate(self.layers):
            ref = ref_u.sigmoid()
            x = layer(x, self.query_pos(ref), ref, maps)
            ref_u_new = ref_u + self.box[i](x)
            box = ref_u_new.sigmoid()
            out["layers"].append((self.cls[i](x)[..., 0], box, self._kpts(self.kpt[i](x), box)))
            ref_u = ref_u_new.detach()
        out["feats"] = x
        return out


class DualPathFusion(nn.Module):
    """Two temporal-conv paths (RGB features, pose) with bidirectional time-step-convolution lateral fusion."""

    def __init__(self, feat_dim: int, joints: int, moves: int, *, channels: int, blocks: int, kernel: int):
        super().__init__()
        pad = kernel // 2
        self.rgb_in = nn.Conv1d(feat_dim, channels, 1)
        self.pose_in = nn.Conv1d(2 * joints, channels, 1)
        conv = lambda: nn.Sequential(nn.Conv1d(channels, channels, kernel, padding=pad), nn.ReLU())  # noqa: E731
        self.rgb = nn.ModuleList(conv() for _ in range(blocks))
        self.pose = nn.ModuleList(conv() for _ in range(blocks))
        # time-step convolution over the channel-concatenated paths, then 1x1 back to the path width
        self.fuse = nn.ModuleList(nn.Sequential(nn.Conv1d(2 * channels, 2 * channels, kernel, padding=pad), nn.ReLU(),
                                                nn.Conv1d(2 * channels, channels, 1)) for _ in range(blocks))
        self.pose_out = nn.Conv1d(channels, 2 * joints, 1)
        self.move_out = nn.Conv1d(channels, moves, 1)
        nn.init.zeros_(self.pose_out.weight)
        nn.init.zeros_(self.pose_out.bias)

    def forward(self, feats: torch.Tensor, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``feats (B, W, F)``, ``pose (B, W, 2J)`` -> (pose residual ``(B, W, 2J)``, move logits ``(B, W, M)``)."""
        r, p = self.rgb_in(feats.transpose(1, 2)), self.pose_in(pose.transpose(1, 2))
        for rb, pb, fb in zip(self.rgb, self.pose, self.fuse):
            r, p = rb(r), pb(p)
            f = fb(torch.cat([r, p], 1))
            r, p = r + f, p + f
        return self.pose_out(p).transpose(1, 2), self.move_out(r).transpose(1, 2)
