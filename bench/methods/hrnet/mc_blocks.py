"""The building blocks of MC-HRNet-AM (paper 000, section 2.1, Eq. 1-5 and Figures 1-3).

The paper describes the blocks in words and five equations, without code or layer tables. Where it is silent
the choice follows the two networks its description paraphrases, Lite-HRNet (Yu et al., CVPR 2021: shuffle
stem, cross-resolution weighting) and Dite-HRNet (Li et al., IJCAI 2022: global context modelling, dynamic
convolution), and each such choice is marked "(choice)".

- :class:`ShuffleBlock` — ShuffleNet V2 unit (stage 1: "3x3 convolution and shuffle blocks").
- :class:`GlobalContext` — Eq. 1: ``Z' = Z ⊗ w(re(W_c ⊗ W_1))``: attention pooling ``W_1 = softmax_HW(conv1x1 Z)``
  (N x HW x 1) against ``W_c = Z`` (N x C x HW), reshaped back to N x C x 1 x 1 and transformed by ``w`` =
  1x1 conv → LayerNorm (the "normalisation on the minimum channel features") → ReLU → 1x1 conv → sigmoid, then
  multiplied into ``Z`` (channel weighting).
- :class:`SpatialWeighting` — Eq. 2: ``Z_s = Z · us(Sig(conv(nor(conv(Z'_b)))))``: every branch pooled to the
  smallest resolution ``h_m x w_m`` and concatenated, conv → BN → ReLU → conv → sigmoid, split per branch and
  upsampled back (cross-resolution weighting).
- :class:`DynamicConv` — Eq. 3: ``Y = {Σ_i Sig(conv(conv1d(Gap(z))))_i W_i} * Z``: ``n`` parallel bias-free
  depthwise 3x3 kernels mixed per sample by attention from global pooling, a 1D convolution across channels
  (local cross-channel interaction, k = 3) and a 1x1 projection to ``n`` weights.
- :class:`CoordinateAttention` — Eq. 4-5 (Hou et al., CVPR 2021): 1D pooling along H and W, concatenation,
  shared 1x1 conv ``F_1`` with reduced channels and a nonlinearity ``δ``, split, per-direction 1x1 conv and
  sigmoid; ``y = x · a_h · a_w`` and the output ``C_h = W_c y + x`` (1x1 conv ``W_c`` plus the skip ``x_s``).
- :class:`MCBlock` — one multi-dimensional convolution block across all branches of a module: each branch is
  split in two channel halves (choice, as Lite-/Dite-HRNet, which keeps the cost low); one half passes
  spatial weighting → dynamic convolution + BN → global context weighting, then the halves are concatenated
  and channel-shuffled.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

__all__ = ["ShuffleBlock", "GlobalContext", "SpatialWeighting", "DynamicConv", "CoordinateAttention", "MCBlock",
           "channel_shuffle", "conv_bn"]


def conv_bn(cin: int, cout: int, k: int = 1, stride: int = 1, groups: int = 1, relu: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = [nn.Conv2d(cin, cout, k, stride, k // 2, groups=groups, bias=False), nn.BatchNorm2d(cout)]
    if relu:
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


def channel_shuffle(x: torch.Tensor, groups: int = 2) -> torch.Tensor:
    n, c, h, w = x.shape
    return x.view(n, groups, c // groups, h, w).transpose(1, 2).reshape(n, c, h, w)


class ShuffleBlock(nn.Module):
    """ShuffleNet V2 unit (Ma et al., ECCV 2018); stride 2 halves the resolution with two paths."""

    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.stride = stride
        half = cout // 2
        if stride == 1:
            if cin != cout:
                raise ValueError(f"a stride-1 shuffle block keeps its width, got {cin} -> {cout}")
            bin_ = cin // 2
        else:
            bin_ = cin
            self.left = nn.Sequential(conv_bn(cin, cin, 3, 2, groups=cin, relu=False), conv_bn(cin, half))
        self.right = nn.Sequential(conv_bn(bin_, half), conv_bn(half, half, 3, stride, groups=half, relu=False),
                                   conv_bn(half, cout - half))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.stride == 1:
            a, b = x.chunk(2, dim=1)
            out = torch.cat([a, self.right(b)], dim=1)
        else:
            out = torch.cat([self.left(x), self.right(x)], dim=1)
        return channel_shuffle(out)


class GlobalContext(nn.Module):
    """Eq. 1: attention-pooled global context, transformed, as a sigmoid channel weight on ``Z``."""

    def __init__(self, c: int, ratio: int = 4):
        super().__init__()
        mid = max(c // ratio, 4)
        self.mask = nn.Conv2d(c, 1, 1)                                    # W_1 before the softmax over HW
        self.transform = nn.Sequential(nn.Conv2d(c, mid, 1), nn.LayerNorm([mid, 1, 1]), nn.ReLU(inplace=True),
                                       nn.Conv2d(mid, c, 1))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        n, c, h, w = z.shape
        w1 = torch.softmax(self.mask(z).view(n, h * w, 1), dim=1)         # (N, HW, 1)
        ctx = torch.bmm(z.view(n, c, h * w), w1).view(n, c, 1, 1)        # re(W_c ⊗ W_1): (N, C, 1, 1)
        return z * torch.sigmoid(self.transform(ctx))


class SpatialWeighting(nn.Module):
    """Eq. 2: weights for every branch computed jointly at the smallest resolution and upsampled back."""

    def __init__(self, widths: tuple[int, ...], ratio: int = 8):
        super().__init__()
        self.widths = tuple(widths)
        total = sum(widths)
        mid = max(total // ratio, 4)
        self.body = nn.Sequential(conv_bn(total, mid), nn.Conv2d(mid, total, 1))

    def forward(self, xs: list[torch.Tensor]) -> list[torch.Tensor]:
        hm, wm = xs[-1].shape[-2:]
        pooled = torch.cat([F.adaptive_avg_pool2d(x, (hm, wm)) for x in xs], dim=1)   # (N, ΣC, h_m, w_m)
        weights = torch.sigmoid(self.body(pooled)).split(self.widths, dim=1)
        return [x * F.interpolate(a, size=x.shape[-2:], mode="nearest") for x, a in zip(xs, weights)]


class DynamicConv(nn.Module):
    """Eq. 3: per-sample mixture of ``n`` bias-free depthwise 3x3 kernels, attention from GAP → conv1d → 1x1."""

    def __init__(self, c: int, kernels: int = 4, k1d: int = 3):
        super().__init__()
        self.c, self.n = c, kernels
        self.weight = nn.Parameter(torch.empty(kernels, c, 1, 3, 3))     # W_i, no bias ("paranoid terms")
        for i in range(kernels):
            nn.init.kaiming_uniform_(self.weight[i], a=5 ** 0.5)
        self.eca = nn.Conv1d(1, 1, k1d, padding=k1d // 2, bias=False)    # local cross-channel interaction
        self.attn = nn.Conv2d(c, kernels, 1)                               # to one weight per kernel

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        n, c, h, w = z.shape
        g = self.eca(z.mean(dim=(2, 3)).unsqueeze(1)).view(n, c, 1, 1)   # (N, C, 1, 1)
        alpha = torch.sigmoid(self.attn(g)).view(n, self.n)               # (N, n)
        kernel = torch.einsum("nk,kcihw->ncihw", alpha, self.weight)      # (N, C, 1, 3, 3)
        # one grouped convolution over the batch applies each sample's own kernel
        y = F.conv2d(z.reshape(1, n * c, h, w), kernel.reshape(n * c, 1, 3, 3), padding=1, groups=n * c)
        return y.view(n, c, h, w)


class CoordinateAttention(nn.Module):
    """Eq. 4-5: direction-aware attention ``y = x a_h a_w``, output ``W_c y + x``."""

    def __init__(self, c: int, ratio: int = 8):
        super().__init__()
        mid = max(c // ratio, 8)
        self.f1 = conv_bn(c, mid)                                          # F_1, δ = ReLU (choice: h-swish in CA)
        self.fh, self.fw = nn.Conv2d(mid, c, 1), nn.Conv2d(mid, c, 1)
        self.wc = conv_bn(c, c, relu=False)                                # W_c of Eq. 5

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, c, h, w = x.shape
        th = x.mean(dim=3, keepdim=True)                                   # T^h: (N, C, H, 1)
        tw = x.mean(dim=2, keepdim=True).transpose(2, 3)                   # T^w: (N, C, W, 1)
        f = self.f1(torch.cat([th, tw], dim=2))                            # Eq. 4: f = δ(F_1([T^h, T^w]))
        fh, fw = f.split([h, w], dim=2)
        y = x * torch.sigmoid(self.fh(fh)) * torch.sigmoid(self.fw(fw.transpose(2, 3)))
        return self.wc(y) + x                                              # Eq. 5: C_h = W_c y_h + x_s


class MCBlock(nn.Module):
    """Multi-dimensional convolution over the branches of one module: spatial, convolution and channel weighting."""

    def __init__(self, widths: tuple[int, ...], kernels: int = 4):
        super().__init__()
        halves = tuple(w // 2 for w in widths)
        self.spatial = SpatialWeighting(halves)
        self.dynamic = nn.ModuleList(DynamicConv(h, kernels) for h in halves)
        self.bn = nn.ModuleList(nn.BatchNorm2d(h) for h in halves)
        self.context = nn.ModuleList(GlobalContext(h) for h in halves)

    def forward(self, xs: list[torch.Tensor]) -> list[torch.Tensor]:
        kept, work = zip(*(x.chunk(2, dim=1) for x in xs))
        work = self.spatial(list(work))
        out = []
        for a, b, dyn, bn, ctx in zip(kept, work, self.dynamic, self.bn, self.context):
            b = ctx(bn(dyn(b)))
            out.append(channel_shuffle(torch.cat([a, b], dim=1)))
        return out
