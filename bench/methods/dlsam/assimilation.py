"""Latent-space data assimilation: the initial D-LSAM design (paper 001, 3.3) and Method 4 (5.2.4).

Initial design (``SequentialAssimilation``, the authors' ``DeepLatentSpaceAssimilationModel``): the past
full-body window is encoded by the WAE and the time-stepping encoder; the state starts at the newest past
latent with a learned log-variance. For each missing frame, in order:

1. time-stepping predicts ``z_pred = (μ_pred, log σ_pred)`` from the previous (flow-transformed) sample;
2. the observation model (a GCN over the real-time joints) embeds that frame's observation ``z_obs``;
3. distribution proposal (3.3.1): cross-attention of ``z_pred`` to ``z_obs`` gives ``(μ_prop, log σ_prop)``;
4. selective update (3.3.2, Mamba-style gate): ``g = sigmoid(FC(cross-attention(state, proposal)))``,
   ``μ = (1 - g) μ + g μ_prop`` (eq. 3) and ``σ² = (1 - g)² σ² + g² σ_prop²`` (eq. 4; the variance of the
   gated sum. The authors' code writes ``1 - g²`` for the first factor);
5. a sample (the mean at inference) goes through the normalising flow and is decoded by the WAE.

Method 4 (``ObservationAssimilation``, the authors' ``DeepLatentSpaceAssimilationModelV4``): no time-stepping
model. The observation sequence of the missing frames (embedded per frame, time positions ``C .. C+S-1``)
cross-attends to the past window (positions ``0 .. C-1``) to initialise the missing latents; then blocks
alternately cross-attend to the observation sequence and to the past, and heads give mean and log-variance,
sampled, flowed and decoded as above, for all missing frames in one batch. One change for causality: the
cross-attention to the observations is masked so that frame ``i`` sees observations ``<= i`` only. The authors
train on 12-frame windows and, at inference, feed 12 observation frames starting after the newest full-body
frame, which for a delay under 12 frames includes frames after "now"; masked, a window cut at "now" gives
exactly the outputs the full window would give up to "now".
"""

from __future__ import annotations

import torch
from torch import nn

from bench.methods.dlsam.flow import make_flow
from bench.methods.dlsam.time_stepping import TimeStepping, gaussian_nll, soft_clip, soft_dtw
from bench.methods.dlsam.wae import WAE, GCNEncoder

__all__ = ["SequentialAssimilation", "ObservationAssimilation", "assimilation_loss"]


def _ffn(dim: int, dropout: float) -> nn.Module:
    return nn.Sequential(nn.Linear(dim, 4 * dim), nn.ReLU(), nn.Linear(4 * dim, dim), nn.Dropout(dropout))


class FusionLayer(nn.Module):
    """3.3.1: ``(μ_pred, log σ_pred) (B, 1, 2L)`` x ``z_obs (B, 1, L)`` -> ``μ_prop, log σ_prop (B, 1, L)``."""

    def __init__(self, latent: int, heads: int, dropout: float):
        super().__init__()
        dim = 2 * latent
        self.obs_proj = nn.Linear(latent, dim)
        self.n1, self.n2, self.n3 = (nn.LayerNorm(dim, eps=1e-6) for _ in range(3))
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.cross_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.ffn = _ffn(dim, dropout)
        self.mean, self.logvar = nn.Linear(dim, latent), nn.Linear(dim, latent)

    def forward(self, pred: torch.Tensor, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        obs = self.obs_proj(obs)
        h = self.n1(pred)
        x = pred + self.drop(self.self_attn(h, h, h, need_weights=False)[0])
        x = self.n2(x)
        x = x + self.drop(self.cross_attn(x, obs, obs, need_weights=False)[0])
        x = x + self.ffn(self.n3(x))
        return self.mean(x), soft_clip(self.logvar(x))


class SelectionGate(nn.Module):
    """3.3.2: gate ``(B, 1, L)`` in (0, 1) from the current state and the proposal, both ``(B, 1, 2L)``."""

    def __init__(self, latent: int, heads: int, dropout: float):
        super().__init__()
        dim = 2 * latent
        self.prop_proj = nn.Linear(dim, dim)
        self.n1, self.n2 = nn.LayerNorm(dim, eps=1e-6), nn.LayerNorm(dim, eps=1e-6)
        self.cross_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.ffn = _ffn(dim, dropout)
        self.out = nn.Linear(dim, latent)

    def forward(self, current: torch.Tensor, proposal: torch.Tensor) -> torch.Tensor:
        prop = self.prop_proj(proposal)
        x = self.n1(current)
        x = x + self.drop(self.cross_attn(x, prop, prop, need_weights=False)[0])
        x = x + self.ffn(self.n2(x))
        return torch.sigmoid(self.out(x))


class SequentialAssimilation(nn.Module):
    """The initial design: per missing frame, predict with time-stepping, then correct with the observation."""

    def __init__(self, wae: WAE, ts: TimeStepping, upper_joints: int, obs_widths: tuple[int, ...], heads: int,
                 dropout: float):
        super().__init__()
        self.wae, self.ts = wae, ts
        latent = wae.latent
        self.obs_model = GCNEncoder(upper_joints, obs_widths, latent, dropout)
        self.fusion = FusionLayer(latent, heads, dropout)
        self.gate = SelectionGate(latent, heads, dropout)
        self.initial_logvar = nn.Parameter(torch.full((1, 1, latent), -5.0))

    def trainable(self) -> list[nn.Parameter]:
        """What section 3.3 trains: everything but the WAE and the time-stepping encoder (frozen, pre-trained)."""
        frozen = {id(p) for p in self.wae.parameters()}
        frozen |= {id(p) for m in (self.ts.enc_embed, self.ts.enc_blocks) for p in m.parameters()}
        return [p for p in self.parameters() if id(p) not in frozen]

    def forward(self, past: torch.Tensor, obs: torch.Tensor, noise: torch.Tensor | None = None):
        """``past (B, C, J, 3)``, ``obs (B, S, Ju, 3)`` root-centred metres -> poses ``(B, S, J, 3)``, means,
        log-variances ``(B, S, L)``. ``noise (B, S, L)``: reparameterisation draws (training), None: the mean."""
        z_past = self.wae.encode(past)                                  # (B, C, L)
        memory = self.ts.encode_context(z_past)
        mean = z_past[:, -1:]
        logvar = self.initial_logvar.expand(past.shape[0], 1, -1)
        inp = mean
        z_obs = self.obs_model(obs.reshape(-1, *obs.shape[2:])).reshape(*obs.shape[:2], -1)   # (B, S, L)
        means, logvars, outs = [], [], []
        for s in range(obs.shape[1]):
            p_mean, p_logvar = self.ts.decode_step(inp, memory, s)
            u_mean, u_logvar = self.fusion(torch.cat([p_mean, p_logvar], -1), z_obs[:, s : s + 1])
            g = self.gate(torch.cat([mean, logvar], -1), torch.cat([u_mean, u_logvar], -1))
            mean = (1 - g) * mean + g * u_mean
            logvar = torch.logaddexp(2 * torch.log1p(-g + 1e-6) + logvar, 2 * torch.log(g + 1e-6) + u_logvar)
            z = mean if noise is None else mean + torch.exp(0.5 * logvar) * noise[:, s : s + 1]
            inp, _ = self.ts.flow(z)
            means.append(mean), logvars.append(logvar), outs.append(inp)
        return self.wae.decode(torch.cat(outs, 1)), torch.cat(means, 1), torch.cat(logvars, 1)


class CrossAttentionBlock(nn.Module):
    """The authors' v2 ``CrossAttentionBlock``: pre-norm cross-attention and a feed-forward, both residual."""

    def __init__(self, dim: int, heads: int, dropout: float):
        super().__init__()
        self.nq, self.nc = nn.LayerNorm(dim, eps=1e-6), nn.LayerNorm(dim, eps=1e-6)
        self.attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.ffn = nn.Sequential(nn.Linear(dim, 4 * dim), nn.ReLU(), nn.Dropout(dropout), nn.Linear(4 * dim, dim),
                                 nn.Dropout(dropout))

    def forward(self, q: torch.Tensor, ctx: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        c = self.nc(ctx)
        out = q + self.drop(self.attn(self.nq(q), c, c, attn_mask=mask, need_weights=False)[0])
        return out + self.ffn(out)


class ObservationAssimilation(nn.Module):
    """Method 4: observation-initialised batch correction of all missing frames."""

    def __init__(self, wae: WAE, upper_joints: int, obs_widths: tuple[int, ...], dim: int, heads: int,
                 blocks: int, context: int, horizon: int, flows: int, dropout: float):
        super().__init__()
        self.wae, self.context = wae, context
        latent = wae.latent
        self.obs_model = GCNEncoder(upper_joints, obs_widths, latent, dropout)
        self.obs_proj, self.ctx_proj = nn.Linear(latent, dim), nn.Linear(latent, dim)
        self.time = nn.Embedding(context + horizon, dim)
        self.init_cross = CrossAttentionBlock(dim, heads, dropout)
        self.obs_blocks = nn.ModuleList(CrossAttentionBlock(dim, heads, dropout) for _ in range(blocks))
        self.ctx_blocks = nn.ModuleList(CrossAttentionBlock(dim, heads, dropout) for _ in range(blocks))
        self.norm = nn.LayerNorm(dim, eps=1e-6)
        self.mean, self.logvar = nn.Linear(dim, latent), nn.Linear(dim, latent)
        self.flow = make_flow(latent, flows)

    def trainable(self) -> list[nn.Parameter]:
        frozen = {id(p) for p in self.wae.parameters()}
        return [p for p in self.parameters() if id(p) not in frozen]

    def forward(self, past: torch.Tensor, obs: torch.Tensor, noise: torch.Tensor | None = None):
        """Same contract as :meth:`SequentialAssimilation.forward`."""
        c, s = past.shape[1], obs.shape[1]
        z_obs = self.obs_model(obs.reshape(-1, *obs.shape[2:])).reshape(*obs.shape[:2], -1)
        ctx = self.ctx_proj(self.wae.encode(past)) + self.time.weight[self.context - c : self.context]
        o = self.obs_proj(z_obs) + self.time.weight[self.context : self.context + s]
        causal = torch.triu(torch.ones(s, s, dtype=torch.bool), diagonal=1)   # True: frame j > i is hidden
        x = self.init_cross(o, ctx)
        for ob, cb in zip(self.obs_blocks, self.ctx_blocks):
            x = cb(ob(x, o, causal), ctx)
        x = self.norm(x)
        mean, logvar = self.mean(x), soft_clip(self.logvar(x))
        z = mean if noise is None else mean + torch.exp(0.5 * logvar) * noise
        zt, _ = self.flow(z)
        return self.wae.decode(zt), mean, logvar


def assimilation_loss(poses: torch.Tensor, mean: torch.Tensor, logvar: torch.Tensor, target: torch.Tensor,
                      latent_target: torch.Tensor, weights: tuple[float, float, float], mse_frames: int,
                      gamma: float, log_det: torch.Tensor | None = None) -> torch.Tensor:
    """``nll_w·NLL + dtw_w·soft-DTW + mse_w·MSE(first mse_frames)``; poses/target ``(B, S, J, 3)`` metres."""
    nll_w, dtw_w, mse_w = weights
    nll = gaussian_nll(latent_target, mean, logvar)
    if log_det is not None:
        nll = nll - log_det[..., None]
    b, s = poses.shape[:2]
    dtw = soft_dtw(poses.reshape(b, s, -1), target.reshape(b, s, -1), gamma).mean()
    k = min(mse_frames, s)
    mse = (poses[:, :k] - target[:, :k]).pow(2).mean()
    return nll_w * nll.mean() + dtw_w * dtw + mse_w * mse
