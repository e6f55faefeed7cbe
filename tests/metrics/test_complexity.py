"""Params and FLOPs (FlopCounterMode: 2 x MACs) on modules whose counts are known by hand."""

from __future__ import annotations

import subprocess
import sys

import pytest
import torch

from bench.core.errors import MetricError
from bench.metrics.complexity import complexity, count_flops, count_params


def test_mlp_by_hand():
    m = torch.nn.Sequential(torch.nn.Linear(10, 20), torch.nn.ReLU(), torch.nn.Linear(20, 5))
    assert count_params(m) == (10 * 20 + 20) + (20 * 5 + 5)
    # batch 4: MACs 4*10*20 + 4*20*5 = 1200, FLOPs twice that; ReLU and bias adds are not counted
    assert count_flops(m, (4, 10)) == 2 * (4 * 10 * 20 + 4 * 20 * 5)
    assert complexity(m, (4, 10)) == {"params": 325.0, "flops": 2400.0}


def test_conv_by_hand_and_training_flag_restored():
    m = torch.nn.Conv2d(3, 8, kernel_size=3, padding=1, bias=False)
    m.train()
    # one output value = 3*3*3 MACs; 8 x 16 x 16 outputs
    assert count_flops(m, (1, 3, 16, 16)) == 2 * 8 * 16 * 16 * 27
    assert m.training
    m.weight.requires_grad_(False)
    assert count_params(m) == 216 and count_params(m, trainable_only=True) == 0


def test_each_submodules_flag_is_restored():
    """A fresh wrapper (training mode) around a trained network (eval mode): counting must not flip the network."""
    net = torch.nn.Sequential(torch.nn.Linear(4, 4), torch.nn.Dropout(0.5)).eval()

    class Wrapper(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.net = net

        def forward(self, x):
            return self.net(x)

    w = Wrapper()
    assert w.training and not net.training
    count_flops(w, (1, 4))
    assert w.training and not net.training and not net[1].training


def test_several_inputs():
    class Bilinear(torch.nn.Module):
        def forward(self, a, b):
            return a @ b

    assert count_flops(Bilinear(), [(2, 3), (3, 4)]) == 2 * 2 * 3 * 4


def test_import_does_not_load_torch():
    code = "import sys, bench.metrics.complexity; raise SystemExit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_bad_inputs():
    with pytest.raises(MetricError, match="torch.nn.Module"):
        count_params(object())
    with pytest.raises(MetricError, match=r"forward pass at input shape \(4, 11\) failed"):
        count_flops(torch.nn.Linear(10, 2), (4, 11))
    with pytest.raises(MetricError, match="positive ints"):
        count_flops(torch.nn.Linear(10, 2), (4, 0))
    with pytest.raises(MetricError, match="empty shape"):
        count_flops(torch.nn.Linear(10, 2), ())
