"""The three training stages of paper 001 (section 4.2): WAE, then time-stepping, then assimilation.

Everything here is seeded: batches come from a numpy Generator (epoch permutations), reparameterisation noise
and priors from a torch Generator, and the caller seeds torch before building each network. Data augmentation
follows the authors' ``dataset.py``: a rotation about the vertical axis drawn from -45..45 degrees in 15 degree
steps, a scale in [0.8, 1.2] and 1 mm Gaussian noise, one rotation and scale per window.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np
import torch

from bench.methods.dlsam.assimilation import ObservationAssimilation, SequentialAssimilation, assimilation_loss
from bench.methods.dlsam.time_stepping import TimeStepping
from bench.methods.dlsam.wae import WAE

__all__ = ["augment", "train_wae", "train_time_stepping", "train_assimilation"]

_ANGLES = np.radians(np.arange(-45, 46, 15))


def augment(rng: np.random.Generator, arrays: Sequence[np.ndarray], up: int, enabled: bool) -> list[np.ndarray]:
    """Rotate about axis ``up``, scale and jitter every array ``(B, ..., 3)`` alike per sample."""
    if not enabled:
        return [np.asarray(a, dtype=np.float32) for a in arrays]
    b = arrays[0].shape[0]
    theta = rng.choice(_ANGLES, size=b)
    scale = rng.uniform(0.8, 1.2, size=b)
    a, c = [i for i in range(3) if i != up]
    rot = np.zeros((b, 3, 3))
    rot[:, up, up] = 1.0
    rot[:, a, a] = rot[:, c, c] = np.cos(theta)
    rot[:, a, c], rot[:, c, a] = -np.sin(theta), np.sin(theta)
    out = []
    for arr in arrays:
        flat = arr.reshape(b, -1, 3)
        moved = np.einsum("bni,bji->bnj", flat, rot) * scale[:, None, None]
        moved = moved + rng.normal(0.0, 0.001, size=moved.shape)
        out.append(moved.reshape(arr.shape).astype(np.float32))
    return out


def _steps(n_items: int, batch: int, steps: int, epochs: int) -> int:
    return epochs * math.ceil(n_items / batch) if epochs > 0 else steps


def _batches(rng: np.random.Generator, n_items: int, batch: int, steps: int):
    perm, at = rng.permutation(n_items), 0
    for _ in range(steps):
        if at + batch > n_items:
            perm, at = rng.permutation(n_items), 0
        yield perm[at : at + min(batch, n_items)]
        at += batch


def _run(params: list, loss_of: Callable[[np.ndarray], torch.Tensor], rng: np.random.Generator, n_items: int,
         batch: int, steps: int, lr: float) -> list[float]:
    """Adam with AMSGrad at ``lr`` (the authors' optimiser); returns the loss of every step."""
    opt = torch.optim.Adam(params, lr=lr, amsgrad=True)
    history = []
    for idx in _batches(rng, n_items, batch, steps):
        loss = loss_of(idx)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 5.0)
        opt.step()
        history.append(float(loss.detach()))
    return history


def train_wae(poses: np.ndarray, cfg, up: int, seed: int, init: dict | None = None) -> tuple[WAE, list[float]]:
    """Stage 1 on root-centred truth poses ``(N, J, 3)`` metres; from ``init`` (a state dict, with its
    normalisation) when fine-tuning a pre-trained WAE."""
    torch.manual_seed(seed)
    mean = torch.as_tensor(poses.mean(0), dtype=torch.float32)
    std = torch.as_tensor(poses.std(0), dtype=torch.float32).clamp_min(1e-3)   # the root's zeros stay finite
    wae = WAE(poses.shape[1], cfg.latent, cfg.wae_encoder, cfg.wae_decoder, cfg.dropout, mean, std)
    if init is not None:
        wae.load_state_dict(init)
    rng, gen = np.random.default_rng([seed, 1]), torch.Generator().manual_seed(seed + 1)
    steps = _steps(len(poses), cfg.wae_batch, cfg.wae_steps, cfg.epochs)

    def loss_of(idx):
        (x,) = augment(rng, [poses[idx]], up, cfg.augment)
        prior = torch.randn(len(idx), cfg.latent, generator=gen)
        return wae.loss(torch.from_numpy(x), prior, cfg.mmd_weight, cfg.consistency_weight)[0]

    wae.train()
    history = _run(list(wae.parameters()), loss_of, rng, len(poses), cfg.wae_batch, steps, cfg.lr)
    wae.eval()
    return wae, history


def train_time_stepping(wae: WAE, past: np.ndarray, future: np.ndarray, cfg, up: int,
                        seed: int, init: dict | None = None) -> tuple[TimeStepping, list[float]]:
    """Stage 2 on truth windows ``past (N, C, J, 3)`` -> ``future (N, H, J, 3)``; the WAE stays frozen. From
    ``init`` (a state dict) when fine-tuning."""
    torch.manual_seed(seed)
    ts = TimeStepping(cfg.latent, cfg.dim, cfg.heads, cfg.blocks, cfg.context, cfg.horizon, cfg.flows, cfg.dropout)
    if init is not None:
        ts.load_state_dict(init)
    rng, gen = np.random.default_rng([seed, 2]), torch.Generator().manual_seed(seed + 2)
    steps = _steps(len(past), cfg.batch, cfg.ts_steps, cfg.epochs)
    for p in wae.parameters():
        p.requires_grad_(False)

    def loss_of(idx):
        p, f = (torch.from_numpy(a) for a in augment(rng, [past[idx], future[idx]], up, cfg.augment))
        noise = torch.randn(len(idx), f.shape[1], cfg.latent, generator=gen)
        means, logvars, zt, dets = ts.rollout(wae.encode(p), f.shape[1], noise)
        with torch.no_grad():
            z_true = wae.encode(f)
        return assimilation_loss(wae.decode(zt), means, logvars, f, z_true, cfg.ts_weights, cfg.mse_frames,
                                 cfg.sdtw_gamma, log_det=dets)

    ts.train()
    history = _run(list(ts.parameters()), loss_of, rng, len(past), cfg.batch, steps, cfg.lr)
    ts.eval()
    return ts, history


def train_assimilation(model: SequentialAssimilation | ObservationAssimilation, past: np.ndarray, obs: np.ndarray,
                       target: np.ndarray, cfg, up: int, seed: int) -> list[float]:
    """Stage 3 on stream windows: delayed-stream past ``(N, C, J, 3)``, real-time ``obs (N, H, Ju, 3)``,
    truth ``target (N, H, J, 3)``, all root-centred metres. Trains ``model.trainable()`` in place."""
    rng, gen = np.random.default_rng([seed, 3]), torch.Generator().manual_seed(seed + 3)
    steps = _steps(len(past), cfg.batch, cfg.assim_steps, cfg.epochs)
    params = model.trainable()
    for p in model.parameters():
        p.requires_grad_(False)
    for p in params:
        p.requires_grad_(True)

    def loss_of(idx):
        p, o, t = (torch.from_numpy(a) for a in augment(rng, [past[idx], obs[idx], target[idx]], up, cfg.augment))
        noise = torch.randn(len(idx), t.shape[1], cfg.latent, generator=gen)
        poses, means, logvars = model(p, o, noise)
        with torch.no_grad():
            z_true = model.wae.encode(t)
        return assimilation_loss(poses, means, logvars, t, z_true, cfg.assim_weights, cfg.mse_frames, cfg.sdtw_gamma)

    model.train()
    model.wae.eval()                      # frozen: batch-norm statistics stay those of stage 1
    if isinstance(model, SequentialAssimilation):
        model.ts.enc_blocks.eval()
    history = _run(params, loss_of, rng, len(past), cfg.batch, steps, cfg.lr)
    model.eval()
    return history
