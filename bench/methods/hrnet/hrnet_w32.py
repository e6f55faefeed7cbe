"""HRNet (Sun et al., CVPR 2019, "Deep High-Resolution Representation Learning for Human Pose Estimation").

The standard top-down pose network, as in the authors' ``lib/models/pose_hrnet.py`` (HRNet/deep-high-resolution-net
.pytorch, config ``w32_256x192_adam_lr1e-3.yaml``):

- stem: two 3x3 stride-2 convolutions 3 → 64 → 64 (input / 4);
- stage 1: four Bottleneck blocks (64 → 256 channels);
- stages 2-4: 2 / 3 / 4 parallel branches of widths C, 2C, 4C, 8C (W32: C = 32), made of 1 / 4 / 3 high-resolution
  modules; each module runs 4 BasicBlocks per branch and then fuses every branch into every other (upsampling:
  1x1 conv + BN + nearest x2^k; downsampling: chains of 3x3 stride-2 conv + BN);
- head: a 1x1 conv on the highest-resolution branch to 17 heatmaps at input / 4 (64x48 for 256x192).

At 256x192 this is 28.5 M parameters and 7.1 G multiply-accumulates (the "GFLOPs" of the HRNet paper's tables).
torch is imported by this module: import it only where a model is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

__all__ = ["HRNetSpec", "HRNet", "hrnet_w32"]

_BN_MOMENTUM = 0.1


@dataclass(frozen=True, slots=True)
class HRNetSpec:
    """Sizes of one HRNet. ``HRNetSpec()`` is HRNet-W32."""

    width: int = 32                         # C: channels of the highest-resolution branch (W32, W48)
    stem: int = 64                          # stem channels and the Bottleneck planes of stage 1
    stage1_blocks: int = 4                  # Bottleneck blocks in stage 1
    modules: tuple[int, int, int] = (1, 4, 3)   # high-resolution modules in stages 2, 3, 4
    blocks: int = 4                         # BasicBlocks per branch per module
    joints: int = 17                        # heatmaps (COCO-17)


def _bn(c: int) -> nn.BatchNorm2d:
    return nn.BatchNorm2d(c, momentum=_BN_MOMENTUM)


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, cin: int, planes: int, downsample: nn.Module | None = None):
        super().__init__()
        self.conv1, self.bn1 = nn.Conv2d(cin, planes, 3, 1, 1, bias=False), _bn(planes)
        self.conv2, self.bn2 = nn.Conv2d(planes, planes, 3, 1, 1, bias=False), _bn(planes)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + (x if self.downsample is None else self.downsample(x)))


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, cin: int, planes: int, downsample: nn.Module | None = None):
        super().__init__()
        self.conv1, self.bn1 = nn.Conv2d(cin, planes, 1, bias=False), _bn(planes)
        self.conv2, self.bn2 = nn.Conv2d(planes, planes, 3, 1, 1, bias=False), _bn(planes)
        self.conv3, self.bn3 = nn.Conv2d(planes, planes * 4, 1, bias=False), _bn(planes * 4)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        return self.relu(out + (x if self.downsample is None else self.downsample(x)))


def _blocks(block: type, cin: int, planes: int, n: int) -> nn.Sequential:
    out = planes * block.expansion
    down = None if cin == out else nn.Sequential(nn.Conv2d(cin, out, 1, bias=False), _bn(out))
    return nn.Sequential(block(cin, planes, down), *[block(out, planes) for _ in range(n - 1)])


class HighResolutionModule(nn.Module):
    """Parallel BasicBlock branches followed by the exchange unit that fuses every resolution into every other."""

    def __init__(self, widths: tuple[int, ...], blocks: int, multi_scale_output: bool = True):
        super().__init__()
        n = len(widths)
        self.branches = nn.ModuleList(_blocks(BasicBlock, w, w, blocks) for w in widths)
        self.fuse = nn.ModuleList()
        # the network's last module only fuses into the highest resolution, the one the head reads
        for i in range(n if multi_scale_output else 1):   # output branch
            row = nn.ModuleList()
            for j in range(n):                  # input branch
                if j > i:                       # lower resolution: 1x1 conv then upsample by 2^(j-i)
                    row.append(nn.Sequential(nn.Conv2d(widths[j], widths[i], 1, bias=False), _bn(widths[i]),
                                             nn.Upsample(scale_factor=2 ** (j - i), mode="nearest")))
                elif j == i:
                    row.append(nn.Identity())
                else:                           # higher resolution: (i - j) 3x3 stride-2 convs
                    steps = []
                    for k in range(i - j):
                        last = k == i - j - 1
                        cout = widths[i] if last else widths[j]
                        steps += [nn.Conv2d(widths[j], cout, 3, 2, 1, bias=False), _bn(cout)]
                        if not last:
                            steps.append(nn.ReLU(inplace=True))
                    row.append(nn.Sequential(*steps))
            self.fuse.append(row)
        self.relu = nn.ReLU(inplace=True)

    def forward(self, xs: list[torch.Tensor]) -> list[torch.Tensor]:
        xs = [b(x) for b, x in zip(self.branches, xs)]
        if len(xs) == 1:
            return xs
        out = []
        for i, row in enumerate(self.fuse):
            y = xs[i]
            for j, f in enumerate(row):
                if j != i:
                    z = f(xs[j])
                    y = y + z[..., :y.shape[-2], :y.shape[-1]]   # odd sizes: crop the upsampled map
            out.append(self.relu(y))
        return out


def _transition(cin: tuple[int, ...], cout: tuple[int, ...]) -> nn.ModuleList:
    """Between stages: adapt existing branches' widths and create the new lowest-resolution branch."""
    layers = nn.ModuleList()
    for i, c in enumerate(cout):
        if i < len(cin):
            layers.append(nn.Identity() if cin[i] == c else nn.Sequential(
                nn.Conv2d(cin[i], c, 3, 1, 1, bias=False), _bn(c), nn.ReLU(inplace=True)))
        else:
            layers.append(nn.Sequential(nn.Conv2d(cin[-1], c, 3, 2, 1, bias=False), _bn(c), nn.ReLU(inplace=True)))
    return layers


class HRNet(nn.Module):
    """``(N, 3, H, W)`` normalised image → ``(N, joints, H/4, W/4)`` heatmaps."""

    def __init__(self, spec: HRNetSpec = HRNetSpec()):
        super().__init__()
        self.spec = spec
        s, C = spec.stem, spec.width
        self.stem = nn.Sequential(nn.Conv2d(3, s, 3, 2, 1, bias=False), _bn(s), nn.ReLU(inplace=True),
                                  nn.Conv2d(s, s, 3, 2, 1, bias=False), _bn(s), nn.ReLU(inplace=True))
        self.layer1 = _blocks(Bottleneck, s, s, spec.stage1_blocks)
        prev: tuple[int, ...] = (s * Bottleneck.expansion,)
        self.transitions, self.stages = nn.ModuleList(), nn.ModuleList()
        for k, n_modules in enumerate(spec.modules):
            widths = tuple(C * 2 ** b for b in range(k + 2))
            self.transitions.append(_transition(prev, widths))
            last = k == len(spec.modules) - 1
            self.stages.append(nn.Sequential(*[
                HighResolutionModule(widths, spec.blocks, multi_scale_output=not (last and m == n_modules - 1))
                for m in range(n_modules)]))
            prev = widths
        self.head = nn.Conv2d(C, spec.joints, 1)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.normal_(m.weight, std=0.001)     # as pose_hrnet.init_weights
                if m.bias is not None:
                    nn.init.zeros_(m.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        xs = [self.layer1(self.stem(x))]
        for trans, stage in zip(self.transitions, self.stages):
            # the new branch comes from the lowest-resolution output of the previous stage
            xs = [t(xs[i] if i < len(xs) else xs[-1]) for i, t in enumerate(trans)]
            xs = stage(xs)                      # nn.Sequential passes the list of branches along
        return self.head(xs[0])


def hrnet_w32(joints: int = 17) -> HRNet:
    """The standard HRNet-W32 (28.5 M parameters)."""
    return HRNet(HRNetSpec(joints=joints))
