"""Pre-convolution and stacked Hourglass modules with intermediate supervision (paper 000, 2.2, Figure 4).

"The input values are pre-convolved to generate an initial feature map. Then, multiple Hourglass modules are used
to gradually extract multi-scale features. The output layer of each Hourglass module adds intermediate
supervision." The Hourglass is Newell et al.'s (ECCV 2016): recursive down/up-sampling with residual skips; the
intermediate supervision is a keypoint heatmap head after every module (their scheme, the usual supervision of
an hourglass; paper 000 does not say what is supervised), re-injected into the next module. The multi-scale
maps handed to the cross-scale encoder are the last module's output (stride 4) and two stride-2 3x3 convolutions
of it (strides 8 and 16), the S3-S5 pyramid an RT-DETR-style encoder expects.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

__all__ = ["PreConv", "Hourglass", "HourglassBackbone"]


class Residual(nn.Module):
    """Pre-activation bottleneck residual block of the Hourglass paper."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        mid = max(cout // 2, 1)
        self.body = nn.Sequential(nn.BatchNorm2d(cin), nn.ReLU(), nn.Conv2d(cin, mid, 1),
                                  nn.BatchNorm2d(mid), nn.ReLU(), nn.Conv2d(mid, mid, 3, padding=1),
                                  nn.BatchNorm2d(mid), nn.ReLU(), nn.Conv2d(mid, cout, 1))
        self.skip = nn.Identity() if cin == cout else nn.Conv2d(cin, cout, 1)

    def forward(self, x):
        return self.body(x) + self.skip(x)


class PreConv(nn.Module):
    """7x7 stride-2 convolution, a residual block and 2x2 max-pooling: the initial feature map at stride 4."""

    def __init__(self, channels: int):
        super().__init__()
        self.net = nn.Sequential(nn.Conv2d(3, channels, 7, stride=2, padding=3), nn.BatchNorm2d(channels), nn.ReLU(),
                                 Residual(channels, channels), nn.MaxPool2d(2), Residual(channels, channels))

    def forward(self, x):
        return self.net(x)


class Hourglass(nn.Module):
    """One recursive hourglass of ``depth`` halvings; output has the input's size."""

    def __init__(self, depth: int, channels: int):
        super().__init__()
        self.up = Residual(channels, channels)
        self.down = Residual(channels, channels)
        self.inner = Hourglass(depth - 1, channels) if depth > 1 else Residual(channels, channels)
        self.out = Residual(channels, channels)

    def forward(self, x):
        low = self.out(self.inner(self.down(F.max_pool2d(x, 2, ceil_mode=True))))
        return self.up(x) + F.interpolate(low, size=x.shape[-2:], mode="nearest")


class HourglassBackbone(nn.Module):
    """PreConv + ``stacks`` Hourglass modules, each with a heatmap head (intermediate supervision)."""

    def __init__(self, channels: int, stacks: int, depth: int, joints: int, d_model: int):
        super().__init__()
        self.pre = PreConv(channels)
        self.hgs = nn.ModuleList(Hourglass(depth, channels) for _ in range(stacks))
        self.feat = nn.ModuleList(nn.Sequential(Residual(channels, channels), nn.Conv2d(channels, channels, 1),
                                                nn.BatchNorm2d(channels), nn.ReLU()) for _ in range(stacks))
        self.heat = nn.ModuleList(nn.Conv2d(channels, joints, 1) for _ in range(stacks))
        self.merge_f = nn.ModuleList(nn.Conv2d(channels, channels, 1) for _ in range(stacks - 1))
        self.merge_h = nn.ModuleList(nn.Conv2d(joints, channels, 1) for _ in range(stacks - 1))
        self.s4 = nn.Conv2d(channels, d_model, 1)
        self.s8 = nn.Sequential(nn.Conv2d(channels, d_model, 3, stride=2, padding=1), nn.BatchNorm2d(d_model), nn.ReLU())
        self.s16 = nn.Sequential(nn.Conv2d(d_model, d_model, 3, stride=2, padding=1), nn.BatchNorm2d(d_model), nn.ReLU())

    def forward(self, img: torch.Tensor) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """``(B, 3, H, W)`` -> (multi-scale maps at strides 4, 8, 16, heatmaps ``(B, J, H/4, W/4)`` per module)."""
        x = self.pre(img)
        heatmaps = []
        for i, hg in enumerate(self.hgs):
            f = self.feat[i](hg(x))
            h = self.heat[i](f)
            heatmaps.append(h)
            if i < len(self.hgs) - 1:
                x = x + self.merge_f[i](f) + self.merge_h[i](h)
        s8 = self.s8(f)
        return [self.s4(f), s8, self.s16(s8)], heatmaps
