"""D-LSPF (Mücke et al. 2024), paper 001's learned baseline (section 4.2): a particle filter in the WAE latent.

It uses the same components as D-LSAM (the WAE and the variational time-stepping Transformer) but updates on
observations with particle weights and soft resampling instead of cross-attention and gating. Per missing
frame: every particle is propagated by one stochastic time-stepping step (a draw from the predicted Gaussian,
through the flow), decoded, and weighted by the Gaussian likelihood of the real-time joints given its decoded
pose (``obs_std`` metres per axis); the estimate is the weighted mean of the decoded particles; then the
particles are resampled softly with the Gumbel-softmax relaxation (Jang et al. 2016, which the paper cites):
each new particle is ``softmax((log w + Gumbel) / τ)`` times the old particles, and the weights reset to uniform.
"""

from __future__ import annotations

import torch
from torch import nn

from bench.methods.dlsam.time_stepping import TimeStepping
from bench.methods.dlsam.wae import WAE

__all__ = ["LatentParticleFilter"]


class LatentParticleFilter(nn.Module):
    """Particles in the WAE latent; ``upper (Ju,)`` are the skeleton indices of the real-time joints."""

    def __init__(self, wae: WAE, ts: TimeStepping, upper: torch.Tensor, particles: int, init_std: float,
                 obs_std: float, temperature: float):
        super().__init__()
        self.wae, self.ts = wae, ts
        self.register_buffer("upper", upper.long())
        self.particles, self.init_std, self.obs_std, self.temperature = particles, init_std, obs_std, temperature

    def draws(self, steps: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """One output frame's random numbers: normals ``(1 + S, N, L)`` and uniforms ``(S, N, N)``."""
        n = self.particles
        return (torch.randn(1 + steps, n, self.wae.latent, generator=generator),
                torch.rand(steps, n, n, generator=generator))

    def forward(self, past: torch.Tensor, obs: torch.Tensor, draws: torch.Tensor, uniforms: torch.Tensor):
        """``past (B, C, J, 3)``, ``obs (B, S, Ju, 3)`` root-centred metres, ``draws (B, 1+S, N, L)`` and
        ``uniforms (B, S, N, N)`` from :meth:`draws` -> estimates ``(B, S, J, 3)``."""
        b, s = obs.shape[:2]
        n, lat = self.particles, self.wae.latent
        z_past = self.wae.encode(past)                                             # (B, C, L)
        memory = self.ts.encode_context(z_past).repeat_interleave(n, dim=0)        # (B·N, C, dim)
        gumbel = -torch.log(-torch.log(uniforms.clamp(1e-10, 1 - 1e-7)))
        z = (z_past[:, -1:, :] + self.init_std * draws[:, 0]).reshape(b * n, 1, lat)
        out = []
        for step in range(s):
            mean, logvar = self.ts.decode_step(z, memory, step)
            z, _ = self.ts.flow(mean + torch.exp(0.5 * logvar) * draws[:, 1 + step].reshape(b * n, 1, lat))
            poses = self.wae.decode(z).reshape(b, n, *past.shape[2:])             # (B, N, J, 3)
            resid = poses[:, :, self.upper] - obs[:, step : step + 1]
            logw = torch.log_softmax(-0.5 * resid.pow(2).sum((-1, -2)) / self.obs_std**2, dim=-1)   # (B, N)
            out.append(torch.einsum("bn,bnjc->bjc", logw.exp(), poses))
            pick = torch.softmax((logw[:, None, :] + gumbel[:, step]) / self.temperature, dim=-1)   # (B, N, N)
            z = torch.bmm(pick, z.reshape(b, n, lat)).reshape(b * n, 1, lat)
        return torch.stack(out, 1)
