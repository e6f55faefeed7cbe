"""Pose auto-encoder: a Wasserstein auto-encoder with a GCN encoder and a 3-layer MLP decoder (paper 001, 3.1).

Poses enter root-centred (each frame minus its own root) and standardised per coordinate with the training
set's mean and std, as the authors' ``StandardizationLayer`` does. The encoder is a stack of graph
convolutions with a *learned* adjacency (the authors' ``GraphConvolution``: ``A`` is a free J x J weight,
which needs no skeleton graph and so works on any layout), batch norm, ReLU and residuals, then mean pooling
over joints and a linear map to the latent. The decoder is fully connected: hidden layers with ReLU and a
linear output, three layers with the default two hidden widths.

Loss (section 3.1, the D-LSPF recipe): reconstruction MSE + ``mmd_weight`` x MMD between the codes and
N(0, I) samples (RBF kernel, bandwidth = half the mean squared distance, as in the authors' code) +
``consistency_weight`` x MSE between a code and the code of its own reconstruction. The reconstruction MSE
is taken on standardised coordinates so the loss weights do not depend on the unit (the authors' code takes
it in metres; their weights 1 / 0.1 / 0.01 are kept).
"""

from __future__ import annotations

import math

import torch
from torch import nn

__all__ = ["GraphConv", "GCNBlock", "WAE", "mmd_rbf"]


class GraphConv(nn.Module):
    """``x' = Aᵀ x W`` over joints with a learned adjacency ``A (J, J)``: (B, J, C) -> (B, J, C')."""

    def __init__(self, joints: int, c_in: int, c_out: int):
        super().__init__()
        bound = 1 / math.sqrt(joints)
        self.A = nn.Parameter(torch.empty(joints, joints).uniform_(-bound, bound))
        self.W = nn.Parameter(torch.empty(c_in, c_out))
        nn.init.xavier_uniform_(self.W)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.einsum("bvc,vw,co->bwo", x, self.A, self.W)


class GCNBlock(nn.Module):
    """Graph conv -> batch norm -> ReLU -> dropout, plus a residual (1x1 projection when widths differ)."""

    def __init__(self, joints: int, c_in: int, c_out: int, dropout: float):
        super().__init__()
        self.conv = GraphConv(joints, c_in, c_out)
        self.norm = nn.BatchNorm1d(c_out)
        self.drop = nn.Dropout(dropout)
        self.res = nn.Linear(c_in, c_out) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.conv(x)                                               # (B, J, C')
        h = self.norm(h.transpose(1, 2)).transpose(1, 2)
        return self.res(x) + self.drop(torch.relu(h))


class GCNEncoder(nn.Module):
    """GCN blocks over the joints, mean pooling, a linear head: (B, J, 3) -> (B, out)."""

    def __init__(self, joints: int, widths: tuple[int, ...], out: int, dropout: float):
        super().__init__()
        dims = (3, *widths)
        self.blocks = nn.Sequential(*[GCNBlock(joints, a, b, dropout) for a, b in zip(dims[:-1], dims[1:])])
        self.head = nn.Linear(dims[-1], out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.blocks(x).mean(dim=1))


class WAE(nn.Module):
    """Encoder/decoder between root-centred poses in metres ``(..., J, 3)`` and latents ``(..., L)``."""

    def __init__(self, joints: int, latent: int, encoder: tuple[int, ...], decoder: tuple[int, ...],
                 dropout: float, mean: torch.Tensor, std: torch.Tensor):
        super().__init__()
        self.joints, self.latent = joints, latent
        self.register_buffer("mean", mean.reshape(joints, 3).float())   # metres, per coordinate
        self.register_buffer("std", std.reshape(joints, 3).float())
        self.encoder = GCNEncoder(joints, encoder, latent, dropout)
        layers: list[nn.Module] = []
        dims = (latent, *decoder)
        for a, b in zip(dims[:-1], dims[1:]):
            layers += [nn.Linear(a, b), nn.ReLU()]
        self.decoder = nn.Sequential(*layers, nn.Linear(dims[-1], joints * 3))

    def encode_std(self, x_std: torch.Tensor) -> torch.Tensor:
        lead = x_std.shape[:-2]
        return self.encoder(x_std.reshape(-1, self.joints, 3)).reshape(*lead, self.latent)

    def decode_std(self, z: torch.Tensor) -> torch.Tensor:
        return self.decoder(z).reshape(*z.shape[:-1], self.joints, 3)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Root-centred poses in metres ``(..., J, 3)`` -> latents ``(..., L)``."""
        return self.encode_std((x - self.mean) / self.std)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """Latents ``(..., L)`` -> root-centred poses in metres ``(..., J, 3)``."""
        return self.decode_std(z) * self.std + self.mean

    def loss(self, x: torch.Tensor, prior: torch.Tensor, mmd_weight: float,
             consistency_weight: float) -> tuple[torch.Tensor, dict[str, float]]:
        """Section 3.1's loss on a batch of poses ``x (B, J, 3)`` metres; ``prior (B, L)`` N(0, I) samples."""
        x_std = (x - self.mean) / self.std
        z = self.encode_std(x_std)
        recon = self.decode_std(z)
        mse = (recon - x_std).pow(2).mean()
        mmd = mmd_rbf(z, prior)
        consistency = (self.encode_std(recon) - z).pow(2).mean()
        total = mse + mmd_weight * mmd + consistency_weight * consistency
        return total, {"mse": float(mse.detach()), "mmd": float(mmd.detach()), "consistency": float(consistency.detach())}


def mmd_rbf(q: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    """Biased MMD² between samples ``q (B, L)`` and ``p (B, L)``, RBF kernel with the authors' bandwidth."""
    d_qq = torch.cdist(q, q).pow(2)
    d_pp = torch.cdist(p, p).pow(2)
    d_qp = torch.cdist(q, p).pow(2)
    sigma2 = (d_qp.mean() / 2).detach().clamp_min(1e-6)
    k = lambda d: torch.exp(-d / (2 * sigma2))   # noqa: E731
    return k(d_qq).mean() + k(d_pp).mean() - 2 * k(d_qp).mean()
