"""The 17-layer skeleton CNN of paper 003, section 2.3 (Figure 4), in PyTorch. Imported only when a model is built.

Input ``(N, A, J, F)``: attributes as channels (x, y, z and three angles, A = 6), the J = 5 selected joints as
height and F = 30 frames as width. With Keras "same" zero padding in every layer (the paper: "zero padding",
"0 padding ... stride (1, 1) for all convolution layers") this is the layout that reproduces the paper's
flattened size: 5 x 30 -> pool (2,1) -> 3 x 30 -> pool 2x2 -> 2 x 15 -> pool 2x2 -> 1 x 8 -> pool 2x2 -> 1 x 4,
and 256 channels x 1 x 4 = the "1024 features" of the Flattened Layer.

The 17 layers (paper order; BN = batch norm, EN = elastic-net L1 + L2 on the kernel, added to the loss):

 1 input          A x J x F, zero padded
 2 conv1          32 @ 3x3, BN, ReLU
 3 max pool1      (2, 1), same padding
 4 conv2          64 @ 5x5, BN, ReLU
 5 conv3          128 @ 3x3, BN, ReLU
 6 conv4          256 @ 3x3, BN, ReLU
 7 max pool2      2x2
 8 conv5          256 @ 3x3, BN, EN 1e-4 (the paper names no activation for this layer: none is applied)
 9 max pool3      2x2, stride 2
10 conv6          256 @ 3x3, ReLU, dropout 10%
11 max pool4      2x2, dropout 10%
12 conv7          256 @ 3x3, ReLU, dropout 10%, EN 1e-4
13 flatten        256 x 1 x 4 = 1024
14 fc1            256, BN, ReLU, dropout 30%, EN 1e-4
15 fc2            128, BN, ReLU, dropout 30%
16 fc3            64, BN, ReLU, dropout 30%, EN 1e-3
17 output         C classes, softmax (applied by the loss / at prediction)

Keras conventions kept: Glorot-uniform kernels and zero biases, batch norm with epsilon 1e-3 and a Keras-style
``bn_momentum`` (weight of the old running average; Keras' default 0.99 is torch's momentum 0.01), and
``l1_l2(l1=r, l2=r)`` = ``r * (sum |w| + sum w^2)``. ``width`` scales every channel and unit count
(1.0 is the paper; the small default config uses less so that it trains in seconds on two CPU cores).
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

__all__ = ["SkeletonCNNNet", "flattened_size"]



def _pooled(n: int, k: int) -> int:
    return math.ceil(n / k)            # Keras "same" pooling with stride = kernel


def flattened_size(joints: int, frames: int, channels: int) -> int:
    h, w = joints, frames
    for kh, kw in ((2, 1), (2, 2), (2, 2), (2, 2)):
        h, w = _pooled(h, kh), _pooled(w, kw)
    return channels * h * w


class SamePool(nn.Module):
    """Max pooling with stride = kernel and Keras "same" padding: pad right/bottom with -inf, then pool."""

    def __init__(self, kernel: tuple[int, int]):
        super().__init__()
        self.kernel = kernel

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        kh, kw = self.kernel
        ph, pw = (-x.shape[-2]) % kh, (-x.shape[-1]) % kw
        if ph or pw:
            x = F.pad(x, (0, pw, 0, ph), value=float("-inf"))
        return F.max_pool2d(x, self.kernel, self.kernel)


def _conv(cin: int, cout: int, k: int, bn: float | None, relu: bool, dropout: float = 0.0) -> nn.Sequential:
    """``bn``: Keras batch-norm momentum, or None for no batch norm."""
    layers: list[nn.Module] = [nn.Conv2d(cin, cout, k, padding=k // 2)]
    if bn is not None:
        layers.append(nn.BatchNorm2d(cout, eps=1e-3, momentum=1.0 - bn))
    if relu:
        layers.append(nn.ReLU())
    if dropout:
        layers.append(nn.Dropout(dropout))
    return nn.Sequential(*layers)


def _dense(cin: int, cout: int, bn: float, dropout: float) -> nn.Sequential:
    return nn.Sequential(nn.Linear(cin, cout), nn.BatchNorm1d(cout, eps=1e-3, momentum=1.0 - bn), nn.ReLU(),
                         nn.Dropout(dropout))


class SkeletonCNNNet(nn.Module):
    """Paper 003's CNN. ``forward`` returns logits ``(N, C)``; softmax gives the class probabilities."""

    def __init__(self, num_classes: int, *, attributes: int = 6, joints: int = 5, frames: int = 30,
                 width: float = 1.0, conv_dropout: float = 0.1, fc_dropout: float = 0.3,
                 bn_momentum: float = 0.99):
        super().__init__()

        def c(n: int) -> int:
            return max(4, int(round(n * width)))

        m = bn_momentum

        self.features = nn.Sequential(
            _conv(attributes, c(32), 3, bn=m, relu=True),                     # conv1
            SamePool((2, 1)),                                                     # pool1
            _conv(c(32), c(64), 5, bn=m, relu=True),                          # conv2
            _conv(c(64), c(128), 3, bn=m, relu=True),                         # conv3
            _conv(c(128), c(256), 3, bn=m, relu=True),                        # conv4
            SamePool((2, 2)),                                                     # pool2
            _conv(c(256), c(256), 3, bn=m, relu=False),                       # conv5 (EN 1e-4)
            SamePool((2, 2)),                                                     # pool3
            _conv(c(256), c(256), 3, bn=None, relu=True, dropout=conv_dropout),  # conv6
            nn.Sequential(SamePool((2, 2)), nn.Dropout(conv_dropout)),            # pool4
            _conv(c(256), c(256), 3, bn=None, relu=True, dropout=conv_dropout),  # conv7 (EN 1e-4)
        )
        flat = flattened_size(joints, frames, c(256))
        self.classifier = nn.Sequential(
            nn.Flatten(),                                                         # flatten
            _dense(flat, c(256), m, fc_dropout),                                     # fc1 (EN 1e-4)
            _dense(c(256), c(128), m, fc_dropout),                                   # fc2
            _dense(c(128), c(64), m, fc_dropout),                                    # fc3 (EN 1e-3)
            nn.Linear(c(64), num_classes),                                        # output (softmax)
        )
        # (kernel, elastic-net coefficient) pairs of section 2.3
        self.regularised = ((self.features[6][0].weight, 1e-4), (self.features[10][0].weight, 1e-4),
                            (self.classifier[1][0].weight, 1e-4), (self.classifier[3][0].weight, 1e-3))
        for m in self.modules():
            if isinstance(m, (nn.Conv2d, nn.Linear)):
                nn.init.xavier_uniform_(m.weight)
                nn.init.zeros_(m.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.classifier(self.features(x))

    def elastic_net(self) -> torch.Tensor:
        """Keras ``l1_l2(r, r)`` summed over the regularised kernels: ``sum r * (|w|_1 + |w|_2^2)``."""
        return sum(r * (w.abs().sum() + w.pow(2).sum()) for w, r in self.regularised)  # type: ignore[return-value]
