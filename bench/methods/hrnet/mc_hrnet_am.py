"""MC-HRNet-AM: paper 000's lightweight HRNet with multi-dimensional convolution and attention (section 2.1, Fig. 1).

Structure, as section 2.1 describes it:

- four stages; the sub-networks halve the resolution and double the width from one branch to the next, and
  every module of stages 2-4 ends in a multi-resolution fusion of all its parallel branches;
- stage 1 "extracts features and expands the network width through 3x3 convolution and shuffle blocks": a 3x3
  stride-2 conv and a stride-2 ShuffleNet V2 unit (input / 4), as Lite-HRNet's stem;
- every module of stages 2-4 runs multi-dimensional convolution blocks (:class:`~.mc_blocks.MCBlock`: global
  context modelling, spatial weighting and dynamic convolution, Eq. 1-3);
- "to reduce memory consumption ... bilinear interpolation on the upsampling ..., while the downsampling part
  utilizes 3x3 convolution": fusion and transitions upsample bilinearly after a 1x1 conv and downsample with
  3x3 stride-2 (depthwise, then pointwise: choice, as Lite-HRNet) convolutions;
- a coordinate attention module (Eq. 4-5) in stage 3: applied to every branch of stage 3's output (choice:
  once, at the end of the stage, before the transition that creates the fourth-stage resolution);
- the head: a 1x1 conv on the fused highest-resolution branch to 17 heatmaps at input / 4, decoded with
  sub-pixel (DARK) refinement (:mod:`.heatmaps`).

The paper gives no widths or module counts. :class:`MCSpec` defaults to Lite-HRNet-30's layout (widths 40-320,
modules 3 / 8 / 3, two blocks each), which lands at 1.65 M parameters and 0.59 GFLOPs (2 x MACs) at 256x192,
near Table 1's 1.54 M / 0.64 (see tests/methods/test_hrnet.py for the measured numbers).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F

from bench.methods.hrnet.mc_blocks import CoordinateAttention, MCBlock, ShuffleBlock, conv_bn

__all__ = ["MCSpec", "MCHRNetAM", "mc_hrnet_am"]


@dataclass(frozen=True, slots=True)
class MCSpec:
    """Sizes of one MC-HRNet-AM. ``MCSpec()`` is the paper-sized network."""

    stem: int = 32                                 # stage-1 channels (3x3 conv and shuffle block)
    width: int = 40                                # channels of the highest-resolution branch
    modules: tuple[int, int, int] = (3, 8, 3)      # modules in stages 2, 3, 4
    blocks: int = 2                                # MC blocks per module
    kernels: int = 4                               # parallel kernels of the dynamic convolution (Eq. 3: n)
    coordinate_attention: bool = True              # the "AM" of stage 3 (ablation switch)
    joints: int = 17


def _down(cin: int, cout: int) -> nn.Sequential:
    """3x3 stride-2 depthwise conv + BN, then 1x1 conv + BN (+ ReLU)."""
    return nn.Sequential(conv_bn(cin, cin, 3, 2, groups=cin, relu=False), conv_bn(cin, cout))


class _Up(nn.Module):
    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.proj = conv_bn(cin, cout, relu=False)

    def forward(self, x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        return F.interpolate(self.proj(x), size=size, mode="bilinear", align_corners=False)


class MCModule(nn.Module):
    """``blocks`` MC blocks across the branches, then fusion of every resolution into every other."""

    def __init__(self, widths: tuple[int, ...], blocks: int, kernels: int, multi_scale_output: bool = True):
        super().__init__()
        self.blocks = nn.Sequential(*[MCBlock(widths, kernels) for _ in range(blocks)])
        n = len(widths)
        self.fuse = nn.ModuleList()
        for i in range(n if multi_scale_output else 1):
            row = nn.ModuleList()
            for j in range(n):
                if j > i:
                    row.append(_Up(widths[j], widths[i]))
                elif j == i:
                    row.append(nn.Identity())
                else:
                    steps: list[nn.Module] = []
                    for k in range(i - j):
                        last = k == i - j - 1
                        steps.append(_down(widths[j], widths[i] if last else widths[j]))
                    row.append(nn.Sequential(*steps))
            self.fuse.append(row)
        self.relu = nn.ReLU(inplace=True)

    def forward(self, xs: list[torch.Tensor]) -> list[torch.Tensor]:
        xs = self.blocks(xs)
        if len(xs) == 1:
            return xs
        out = []
        for i, row in enumerate(self.fuse):
            y = xs[i]
            for j, f in enumerate(row):
                if j > i:
                    y = y + f(xs[j], y.shape[-2:])
                elif j < i:
                    y = y + f(xs[j])
            out.append(self.relu(y))
        return out


class _Transition(nn.Module):
    def __init__(self, cin: tuple[int, ...], cout: tuple[int, ...]):
        super().__init__()
        self.layers = nn.ModuleList()
        for i, c in enumerate(cout):
            if i < len(cin):
                self.layers.append(nn.Identity() if cin[i] == c else nn.Sequential(
                    conv_bn(cin[i], cin[i], 3, groups=cin[i], relu=False), conv_bn(cin[i], c)))
            else:
                self.layers.append(_down(cin[-1], c))

    def forward(self, xs: list[torch.Tensor]) -> list[torch.Tensor]:
        return [t(xs[i] if i < len(xs) else xs[-1]) for i, t in enumerate(self.layers)]


class MCHRNetAM(nn.Module):
    """``(N, 3, H, W)`` normalised image → ``(N, joints, H/4, W/4)`` heatmaps."""

    def __init__(self, spec: MCSpec = MCSpec()):
        super().__init__()
        self.spec = spec
        s, C = spec.stem, spec.width
        self.stem = nn.Sequential(conv_bn(3, s, 3, 2), ShuffleBlock(s, s, stride=2))
        prev: tuple[int, ...] = (s,)
        self.transitions, self.stages = nn.ModuleList(), nn.ModuleList()
        self.attention = nn.ModuleList()
        for k, n_modules in enumerate(spec.modules):
            widths = tuple(C * 2 ** b for b in range(k + 2))
            self.transitions.append(_Transition(prev, widths))
            last = k == len(spec.modules) - 1
            self.stages.append(nn.Sequential(*[
                MCModule(widths, spec.blocks, spec.kernels, multi_scale_output=not (last and m == n_modules - 1))
                for m in range(n_modules)]))
            use_ca = spec.coordinate_attention and k == 1              # stage 3 (the second of stages 2-4)
            self.attention.append(nn.ModuleList(CoordinateAttention(w) for w in widths) if use_ca
                                  else nn.ModuleList())
            prev = widths
        self.head = nn.Conv2d(C, spec.joints, 1)
        nn.init.normal_(self.head.weight, std=0.001)        # as HRNet's head; the rest keep torch's defaults
        nn.init.zeros_(self.head.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        xs = [self.stem(x)]
        for trans, stage, attn in zip(self.transitions, self.stages, self.attention):
            xs = stage(trans(xs))
            if len(attn):
                xs = [a(x) for a, x in zip(attn, xs)]
        return self.head(xs[0])


def mc_hrnet_am(joints: int = 17) -> MCHRNetAM:
    """The paper-sized MC-HRNet-AM."""
    return MCHRNetAM(MCSpec(joints=joints))
