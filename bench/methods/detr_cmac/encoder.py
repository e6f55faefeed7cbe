"""Cross-scale encoder, position encoding and multi-scale deformable attention (paper 000, 2.2, Eq. 7).

"Input values can achieve fusion processing of different semantic features under cross-scale processing, where
self-attention with position encoding can capture long-distance information. The Fusion module performs feature
fusion processing." — the hybrid encoder of RT-DETR (Zhao et al., CVPR 2024), which this reads as: intra-scale
self-attention with 2D sine position encoding on the coarsest map (AIFI), then cross-scale fusion top-down and
bottom-up with conv fusion blocks (CCFM). The decoder's cross-attention is Deformable DETR's multi-scale
deformable attention (Zhu et al., ICLR 2021): per head m, level l and sampling point k an offset and a weight
``A_mlqk = softmax(AttWe(z_q))`` (Eq. 7, softmax over l and k), values bilinearly sampled and summed.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

__all__ = ["sine_position_2d", "CrossScaleEncoder", "MSDeformAttn"]


def sine_position_2d(h: int, w: int, dim: int, temperature: float = 10000.0) -> torch.Tensor:
    """``(h * w, dim)`` 2D sine-cosine position encoding (DETR / RT-DETR), row-major."""
    y, x = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    q = dim // 4
    omega = 1.0 / temperature ** (torch.arange(q, dtype=torch.float32) / q)
    ox, oy = x.flatten()[:, None] * omega[None], y.flatten()[:, None] * omega[None]
    return torch.cat([ox.sin(), ox.cos(), oy.sin(), oy.cos()], dim=1)


class FusionBlock(nn.Module):
    """The Fusion module: concatenated maps -> 1x1 reduction -> two 3x3 conv blocks with a residual."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.reduce = nn.Sequential(nn.Conv2d(cin, cout, 1), nn.BatchNorm2d(cout), nn.SiLU())
        self.body = nn.Sequential(nn.Conv2d(cout, cout, 3, padding=1), nn.BatchNorm2d(cout), nn.SiLU(),
                                  nn.Conv2d(cout, cout, 3, padding=1), nn.BatchNorm2d(cout), nn.SiLU())

    def forward(self, x):
        x = self.reduce(x)
        return x + self.body(x)


class CrossScaleEncoder(nn.Module):
    """AIFI on the stride-16 map, then CCFM top-down (FPN) and bottom-up (PAN) fusion of the three levels."""

    def __init__(self, d_model: int, heads: int, ffn: int, layers: int, dropout: float = 0.0):
        super().__init__()
        layer = nn.TransformerEncoderLayer(d_model, heads, ffn, dropout, batch_first=True)
        self.aifi = nn.ModuleList(layer if i == 0 else nn.TransformerEncoderLayer(d_model, heads, ffn, dropout,
                                                                                  batch_first=True)
                                  for i in range(layers))
        self.lateral = nn.ModuleList(nn.Conv2d(d_model, d_model, 1) for _ in range(2))
        self.top_down = nn.ModuleList(FusionBlock(2 * d_model, d_model) for _ in range(2))
        self.down = nn.ModuleList(nn.Conv2d(d_model, d_model, 3, stride=2, padding=1) for _ in range(2))
        self.bottom_up = nn.ModuleList(FusionBlock(2 * d_model, d_model) for _ in range(2))

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        s4, s8, s16 = feats
        b, c, h, w = s16.shape
        pos = sine_position_2d(h, w, c).to(s16)
        tok = s16.flatten(2).transpose(1, 2)
        for layer in self.aifi:
            # position encoding added to queries/keys as in RT-DETR (the layer sees pos-augmented tokens)
            tok = layer(tok + pos[None])
        s16 = tok.transpose(1, 2).reshape(b, c, h, w)
        inner = [s16]                                                      # top-down
        for i, low in enumerate((s8, s4)):
            up = F.interpolate(self.lateral[i](inner[-1]), size=low.shape[-2:], mode="nearest")
            inner.append(self.top_down[i](torch.cat([up, low], 1)))
        outs = [inner[-1]]                                                 # bottom-up
        for i, high in enumerate((inner[1], inner[0])):
            d = self.down[i](outs[-1])
            d = F.interpolate(d, size=high.shape[-2:], mode="nearest") if d.shape[-2:] != high.shape[-2:] else d
            outs.append(self.bottom_up[i](torch.cat([d, high], 1)))
        return outs                                                        # strides 4, 8, 16


class MSDeformAttn(nn.Module):
    """Multi-scale deformable attention: ``heads`` x ``levels`` x ``points`` sampled values per query."""

    def __init__(self, d_model: int, heads: int, levels: int, points: int):
        super().__init__()
        if d_model % heads:
            raise ValueError(f"d_model {d_model} must be divisible by heads {heads}")
        self.h, self.l, self.p, self.dh = heads, levels, points, d_model // heads
        self.offsets = nn.Linear(d_model, heads * levels * points * 2)
        self.att_we = nn.Linear(d_model, heads * levels * points)          # AttWe of Eq. 7
        self.value = nn.Linear(d_model, d_model)
        self.out = nn.Linear(d_model, d_model)
        nn.init.zeros_(self.offsets.weight)
        # Deformable DETR's initialisation: points spread on rings around the reference, one direction per head
        theta = torch.arange(heads, dtype=torch.float32) * (2 * math.pi / heads)
        grid = torch.stack([theta.cos(), theta.sin()], -1)
        grid = grid / grid.abs().max(-1, keepdim=True)[0]
        grid = grid[:, None, None, :].repeat(1, levels, points, 1) * torch.arange(1, points + 1).view(1, 1, -1, 1)
        with torch.no_grad():
            self.offsets.bias.copy_(grid.flatten())
        nn.init.zeros_(self.att_we.weight)
        nn.init.zeros_(self.att_we.bias)

    def forward(self, query: torch.Tensor, ref: torch.Tensor, maps: list[torch.Tensor]) -> torch.Tensor:
        """``query (B, Q, d)``, ``ref (B, Q, 4)`` normalised cx, cy, w, h boxes, ``maps`` L x ``(B, d, H_l, W_l)``."""
        b, q, _ = query.shape
        off = self.offsets(query).view(b, q, self.h, self.l, self.p, 2)
        a = self.att_we(query).view(b, q, self.h, self.l * self.p).softmax(-1).view(b, q, self.h, self.l, self.p)
        # offsets scaled by the reference box (Deformable DETR's two-stage / box-reference variant)
        loc = ref[:, :, None, None, None, :2] + off / self.p * ref[:, :, None, None, None, 2:] * 0.5
        out = query.new_zeros(b, self.h, self.dh, q)
        for lvl, m in enumerate(maps):
            hl, wl = m.shape[-2:]
            v = self.value(m.flatten(2).transpose(1, 2)).view(b, hl * wl, self.h, self.dh)
            v = v.permute(0, 2, 3, 1).reshape(b * self.h, self.dh, hl, wl)
            g = (2 * loc[:, :, :, lvl] - 1).permute(0, 2, 1, 3, 4).reshape(b * self.h, q, self.p, 2)
            s = F.grid_sample(v, g, mode="bilinear", padding_mode="zeros", align_corners=False)  # (BH, dh, Q, P)
            w = a[:, :, :, lvl].permute(0, 2, 1, 3).reshape(b * self.h, 1, q, self.p)
            out = out + (s * w).sum(-1).view(b, self.h, self.dh, q)
        return self.out(out.permute(0, 3, 1, 2).reshape(b, q, self.h * self.dh))
