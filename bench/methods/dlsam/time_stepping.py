"""Variational latent time-stepping: a Transformer encoder-decoder over WAE latents (paper 001, 3.2).

As in the authors' ``VariationalTimeSteppingTransformerNF``: the encoder embeds the past latents
``(B, C, L)`` (linear + sinusoidal positions) and runs pre-norm self-attention blocks; the decoder takes one
latent at a time, adds the position of the step, runs self-attention, cross-attention to the encoded past and
a feed-forward layer, and outputs the mean and log-variance of the next latent (log-variance soft-clipped to
[-6, 3] with tanh). A sample (reparameterised) passes through the normalising flow; the transformed sample is
both the next decoder input and what the WAE decodes.

Losses (3.2, eq. 1-2 and 4.2): Gaussian NLL of the encoded truth under the predicted distribution (minus the
flow's log-determinant, as the authors' pre-training code does), soft-DTW (Cuturi and Blondel 2017) between
predicted and true pose sequences, and MSE on the first ``mse_frames`` predicted poses (the authors' code: 3,
i.e. 100 ms), combined with weights.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from bench.methods.dlsam.flow import make_flow

__all__ = ["TimeStepping", "gaussian_nll", "soft_dtw", "soft_clip", "sinusoid"]


def soft_clip(x: torch.Tensor, lo: float = -6.0, hi: float = 3.0) -> torch.Tensor:
    mid, half = (hi + lo) / 2, (hi - lo) / 2
    return mid + half * torch.tanh((x - mid) / half)


def sinusoid(length: int, dim: int) -> torch.Tensor:
    """Standard Transformer positional encoding ``(length, dim)``."""
    pos = torch.arange(length, dtype=torch.float32)[:, None]
    rate = torch.exp(-math.log(10000.0) * torch.arange(0, dim, 2, dtype=torch.float32) / dim)
    pe = torch.zeros(length, dim)
    pe[:, 0::2] = torch.sin(pos * rate)
    pe[:, 1::2] = torch.cos(pos * rate[: dim // 2])
    return pe


def _ffn(dim: int, dropout: float) -> nn.Module:
    return nn.Sequential(nn.Linear(dim, 4 * dim), nn.ReLU(), nn.Linear(4 * dim, dim), nn.Dropout(dropout))


class EncoderBlock(nn.Module):
    def __init__(self, dim: int, heads: int, dropout: float):
        super().__init__()
        self.n1, self.n2 = nn.LayerNorm(dim, eps=1e-6), nn.LayerNorm(dim, eps=1e-6)
        self.attn = nn.MultiheadAttention(dim, heads, dropout=0.0, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.ffn = _ffn(dim, dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.n1(x)
        x = x + self.drop(self.attn(h, h, h, need_weights=False)[0])
        return x + self.ffn(self.n2(x))


class DecoderBlock(nn.Module):
    def __init__(self, dim: int, heads: int, dropout: float):
        super().__init__()
        self.n1, self.n2, self.n3 = (nn.LayerNorm(dim, eps=1e-6) for _ in range(3))
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.cross_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.ffn = _ffn(dim, dropout)

    def forward(self, x: torch.Tensor, memory: torch.Tensor) -> torch.Tensor:
        h = self.n1(x)
        x = x + self.drop(self.self_attn(h, h, h, need_weights=False)[0])
        h = self.n2(x)
        x = x + self.drop(self.cross_attn(h, memory, memory, need_weights=False)[0])
        return x + self.ffn(self.n3(x))


class TimeStepping(nn.Module):
    """Past latents -> a distribution over each next latent, one step at a time."""

    def __init__(self, latent: int, dim: int, heads: int, blocks: int, context: int, horizon: int,
                 flows: int, dropout: float):
        super().__init__()
        self.latent, self.dim, self.horizon = latent, dim, horizon
        self.enc_embed = nn.Linear(latent, dim)
        self.register_buffer("enc_pos", sinusoid(context, dim))
        self.enc_blocks = nn.ModuleList(EncoderBlock(dim, heads, dropout) for _ in range(blocks))
        self.dec_embed = nn.Linear(latent, dim)
        self.register_buffer("dec_pos", sinusoid(horizon, dim))
        self.dec_drop = nn.Dropout(dropout)
        self.dec_blocks = nn.ModuleList(DecoderBlock(dim, heads, dropout) for _ in range(blocks))
        self.dec_out = nn.Linear(dim, dim)
        self.mean_head = nn.Linear(dim, latent)
        self.logvar_head = nn.Linear(dim, latent)
        self.flow = make_flow(latent, flows)

    def encode_context(self, past: torch.Tensor) -> torch.Tensor:
        """``past (B, C, L)`` latents -> memory ``(B, C, dim)``; C may be shorter than the configured context."""
        x = self.enc_embed(past) + self.enc_pos[-past.shape[1]:]
        for block in self.enc_blocks:
            x = block(x)
        return x

    def decode_step(self, latent: torch.Tensor, memory: torch.Tensor, step: int) -> tuple[torch.Tensor, torch.Tensor]:
        """``latent (B, 1, L)`` at step ``step`` (0-based) -> mean, log-variance ``(B, 1, L)``."""
        x = self.dec_drop(self.dec_embed(latent) + self.dec_pos[step])
        for block in self.dec_blocks:
            x = block(x, memory)
        x = self.dec_out(x)
        return self.mean_head(x), soft_clip(self.logvar_head(x))

    def rollout(self, past: torch.Tensor, steps: int, noise: torch.Tensor | None):
        """Autoregressive forecast of ``steps`` latents from ``past (B, C, L)``.

        ``noise (B, steps, L)`` standard normal draws for the reparameterised samples, or None for the mean
        (inference). Returns means, log-variances, flow outputs ``(B, steps, L)`` and log-dets ``(B, steps)``.
        """
        memory = self.encode_context(past)
        inp = past[:, -1:]
        means, logvars, outs, dets = [], [], [], []
        for s in range(steps):
            mean, logvar = self.decode_step(inp, memory, s)
            z = mean if noise is None else mean + torch.exp(0.5 * logvar) * noise[:, s : s + 1]
            zt, ld = self.flow(z)
            means.append(mean), logvars.append(logvar), outs.append(zt), dets.append(ld)
            inp = zt
        return torch.cat(means, 1), torch.cat(logvars, 1), torch.cat(outs, 1), torch.cat(dets, 1)


def gaussian_nll(target: torch.Tensor, mean: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """Eq. (1): elementwise ``0.5 (log 2πσ² + (x - μ)² / σ²)``."""
    var = torch.exp(logvar) + 1e-6
    return 0.5 * (torch.log(2 * math.pi * var) + (target - mean).pow(2) / var)


def soft_dtw(x: torch.Tensor, y: torch.Tensor, gamma: float) -> torch.Tensor:
    """Soft-DTW (eq. 2) between ``x (B, S, F)`` and ``y (B, S', F)`` with squared Euclidean cost: ``(B,)``.

    The recursion ``R[i, j] = cost[i, j] + softmin_γ(R[i-1, j-1], R[i-1, j], R[i, j-1])`` runs over
    anti-diagonals (all cells with ``i + j = d`` at once). Unreachable cells hold a large finite value rather
    than inf, so the backward pass has no NaN.
    """
    big = 1e8
    cost = torch.cdist(x, y).pow(2)                                   # (B, S, S')
    b, n, m = cost.shape
    pad = torch.full((b, n + 1, m + 2), big, dtype=cost.dtype)
    pad = torch.cat([pad[:, :1], torch.cat([pad[:, 1:, :1], cost, pad[:, 1:, m + 1 :]], dim=2)], dim=1)
    i = torch.arange(n + 1)
    prev2 = torch.cat([torch.zeros(b, 1, dtype=cost.dtype), torch.full((b, n), big, dtype=cost.dtype)], 1)  # d = 0
    prev1 = torch.full((b, n + 1), big, dtype=cost.dtype)             # d = 1: R[0, 1], R[1, 0] unreachable
    for d in range(2, n + m + 1):
        j = d - i
        valid = (i >= 1) & (j >= 1) & (j <= m)
        c = pad[:, i, j.clamp(0, m + 1)]                              # (B, n + 1)
        shift = lambda v: torch.cat([torch.full((b, 1), big, dtype=v.dtype), v[:, :-1]], 1)   # noqa: E731 - v[i-1]
        r = torch.stack([shift(prev2), shift(prev1), prev1], dim=-1)
        cur = torch.where(valid, c - gamma * torch.logsumexp(-r / gamma, dim=-1), torch.full_like(c, big))
        prev2, prev1 = prev1, cur
    return prev1[:, n]
