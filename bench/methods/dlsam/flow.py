"""Normalising flow on the latent (paper 001, section 3.2; Rezende and Mohamed 2015).

The authors' code (``model/normalizing_flow.py``) chains planar, affine-coupling and planar layers; so does
:func:`make_flow`. Two corrections to that code, both textbook: the planar layer's log-determinant is
``log|1 + uᵀ h'(wᵀz + b) w|`` (the code sums ``1 - tanh²``), and ``u`` is re-parameterised so that
``wᵀu >= -1``, which keeps the layer invertible.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

__all__ = ["PlanarFlow", "AffineCoupling", "NormalizingFlow", "make_flow"]


class PlanarFlow(nn.Module):
    """``z + û tanh(wᵀz + b)``; returns the transformed latent and ``log|det J|`` per sample."""

    def __init__(self, dim: int):
        super().__init__()
        self.w = nn.Parameter(torch.randn(dim) * 0.05)
        self.u = nn.Parameter(torch.randn(dim) * 0.05)
        self.b = nn.Parameter(torch.zeros(()))

    def forward(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        wu = self.w @ self.u
        u_hat = self.u + (F.softplus(wu) - 1 - wu) * self.w / (self.w @ self.w + 1e-8)   # wᵀû >= -1
        lin = z @ self.w + self.b                                                         # (...,)
        h = torch.tanh(lin)
        out = z + h[..., None] * u_hat
        psi = (1 - h**2)[..., None] * self.w                                              # (..., L)
        return out, torch.log(torch.abs(1 + psi @ u_hat) + 1e-8)


class AffineCoupling(nn.Module):
    """RealNVP-style coupling: the first half is scaled and shifted by functions of the second half."""

    def __init__(self, dim: int):
        super().__init__()
        self.half = dim // 2
        rest = dim - self.half
        self.scale = nn.Sequential(nn.Linear(rest, 4 * self.half), nn.ReLU(), nn.Linear(4 * self.half, self.half),
                                   nn.Tanh())
        self.shift = nn.Sequential(nn.Linear(rest, 4 * self.half), nn.ReLU(), nn.Linear(4 * self.half, self.half))

    def forward(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z0, z1 = z[..., : self.half], z[..., self.half :]
        s = self.scale(z1)
        out = torch.cat([z0 * torch.exp(s) + self.shift(z1), z1], dim=-1)
        return out, s.sum(-1)


class NormalizingFlow(nn.Module):
    """A sequence of flow layers; returns the output and the summed log-determinant (..., )."""

    def __init__(self, layers: list[nn.Module]):
        super().__init__()
        self.layers = nn.ModuleList(layers)

    def forward(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        log_det = torch.zeros(z.shape[:-1], dtype=z.dtype)
        for layer in self.layers:
            z, ld = layer(z)
            log_det = log_det + ld
        return z, log_det


def make_flow(dim: int, num_layers: int) -> NormalizingFlow:
    """Planar and coupling layers alternating, starting with planar (the authors' planar-coupling-planar)."""
    return NormalizingFlow([PlanarFlow(dim) if i % 2 == 0 else AffineCoupling(dim) for i in range(num_layers)])
