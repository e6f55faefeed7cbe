"""The Cerebellar Model Articulation Controller (Albus 1975) that tracks each joint's pose curve (paper 000, 2.2).

Paper 000: "CMAC, as a local approximation neural network, achieves nonlinear mapping of variable data by
dividing the input space into multiple local regions such as associative space, receptive space, and weight
space" and is used for "trajectory tracking ... adaptive control of local actions" (Figure 5). Here:

* receptive space — each input dimension is quantised with step ``quantum``; ``tilings`` (C) overlapping
  quantisations, offset from each other by ``quantum / C`` times Albus' displacement vector ``(1, 3, 5, ...)``,
  so an input activates exactly C receptive fields and nearby inputs share most of them (local generalisation
  over ``C x quantum``);
* associative space -> weight space — every active field (tiling, cell coordinates) is hashed into a weight
  memory of ``memory`` rows (``(memory, outputs)``), the classic way to keep a large input space small;
* output = sum of the C active weight rows; LMS (Widrow-Hoff) update ``w += beta / C * (target - output)`` on the
  active rows only.

:class:`CurveCMAC` applies it to a tracked curve: input = frame time, output = the joint coordinates, trained
by LMS over the observed frames (several seeded passes), read back at every frame of the track — it smooths the
detections and fills frames the detector missed. numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.core.errors import ConfigError

__all__ = ["CMAC", "CurveCMAC"]

_PRIMES = np.array([73856093, 19349663, 83492791, 50331653, 12582917, 25165843], dtype=np.int64)


class CMAC:
    """A hashed, tiled CMAC mapping ``(N, D)`` inputs to ``(N, K)`` outputs."""

    def __init__(self, inputs: int, outputs: int, *, quantum: float | np.ndarray, tilings: int = 8,
                 memory: int = 4096, beta: float = 0.5, seed: int = 0):
        if inputs < 1 or inputs > len(_PRIMES) or outputs < 1:
            raise ConfigError(f"CMAC: expected 1..{len(_PRIMES)} inputs and >= 1 outputs, got {inputs}, {outputs}")
        q = np.broadcast_to(np.asarray(quantum, float), (inputs,)).copy()
        if not (np.isfinite(q).all() and (q > 0).all()):
            raise ConfigError(f"CMAC: quantum must be > 0, got {quantum!r}")
        if tilings < 1 or memory < tilings or not 0 < beta <= 1:
            raise ConfigError(f"CMAC: expected tilings >= 1, memory >= tilings and 0 < beta <= 1, got "
                              f"{tilings}, {memory}, {beta}")
        self.quantum, self.tilings, self.memory, self.beta = q, tilings, memory, beta
        # Albus' displacement vector: tiling k is shifted by k * (1, 3, 5, ...) / C quanta (mod one quantum)
        disp = (np.arange(tilings)[:, None] * (2 * np.arange(inputs)[None] + 1)) % tilings
        self.offsets = disp / tilings * q                                  # (C, D)
        self.weights = np.zeros((memory, outputs))
        self._salt = int(np.random.default_rng(seed).integers(1, 2 ** 31))

    def active(self, x: np.ndarray) -> np.ndarray:
        """``(N, D)`` -> ``(N, C)`` memory rows of the receptive fields the inputs fall in."""
        x = np.atleast_2d(np.asarray(x, float))
        cells = np.floor((x[:, None, :] + self.offsets[None]) / self.quantum).astype(np.int64)   # (N, C, D)
        h = (cells * _PRIMES[: x.shape[1]]).sum(-1) ^ (np.arange(self.tilings) * 2654435761 + self._salt)
        return np.mod(h, self.memory)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.weights[self.active(x)].sum(axis=1)                   # (N, K)

    def update(self, x: np.ndarray, target: np.ndarray, weight: float | np.ndarray = 1.0) -> np.ndarray:
        """One LMS step per sample, in order; returns the errors before each step ``(N, K)``."""
        rows = self.active(x)
        t = np.atleast_2d(np.asarray(target, float))
        w = np.broadcast_to(np.asarray(weight, float), (len(rows),))
        errs = np.empty_like(t)
        for i in range(len(rows)):
            e = t[i] - self.weights[rows[i]].sum(0)
            errs[i] = e
            np.add.at(self.weights, rows[i], (self.beta * w[i] / self.tilings) * e)
        return errs


@dataclass(frozen=True, slots=True)
class CurveCMAC:
    """Smooths a tracked curve ``values (N, K)`` at frame times ``(N,)`` with a CMAC over time."""

    field_frames: float = 8.0   # generalisation width C x quantum, in frames (quantum 2 frames: no memorising
    tilings: int = 4            # single noisy frames; a finer quantum reproduces the noise)
    memory: int = 4096
    beta: float = 0.2
    epochs: int = 10            # LMS passes over the observed frames, each in a seeded random order

    def __post_init__(self) -> None:
        if not (self.field_frames > 0 and self.tilings >= 1 and self.epochs >= 1 and 0 < self.beta <= 1):
            raise ConfigError(f"CurveCMAC: expected field_frames > 0, tilings >= 1, epochs >= 1, 0 < beta <= 1, "
                              f"got {self.field_frames}, {self.tilings}, {self.epochs}, {self.beta}")

    def smooth(self, times: np.ndarray, values: np.ndarray, query: np.ndarray, *,
               weights: np.ndarray | None = None, seed: int = 0) -> np.ndarray:
        """Fit on the finite rows of ``values`` and return the curve at ``query (M,)`` frame times, ``(M, K)``."""
        v = np.asarray(values, float)
        ok = np.isfinite(v).all(1)
        if not ok.any():
            return np.full((len(query), v.shape[1]), np.nan)
        t, v = np.asarray(times, float)[ok][:, None], v[ok]
        w = np.ones(len(t)) if weights is None else np.asarray(weights, float)[ok]
        mean = (v * w[:, None]).sum(0) / max(w.sum(), 1e-9)
        net = CMAC(1, v.shape[1], quantum=self.field_frames / self.tilings, tilings=self.tilings,
                   memory=self.memory, beta=self.beta, seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(self.epochs):
            order = rng.permutation(len(t))
            net.update(t[order], v[order] - mean, w[order])
        return net(np.asarray(query, float)[:, None]) + mean
