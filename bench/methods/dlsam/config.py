"""Configs of the latent-space fusion methods (paper 001). Small defaults train in seconds on 2 CPU cores;
``full()`` gives the paper's / authors' sizes (latent 64, 256-d embeddings, 30 epochs, batch 64, dropout 0.2).

The authors tuned the WAE's GCN widths and the Transformer's depth with Optuna and did not publish the values;
``full()`` uses the observation model's published widths (512, 256) for the GCN encoders, a (256, 256)
decoder and two Transformer blocks for time-stepping; Method 4 uses the released single correction block.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from bench.core.errors import ConfigError

__all__ = ["LatentConfig", "DLSAMConfig", "DLSAMM4Config", "DLSPFConfig"]

_INTS = ("context", "horizon", "latent", "wae_steps", "wae_batch", "dim", "heads", "blocks", "batch", "stride")


@dataclass(frozen=True, slots=True)
class LatentConfig:
    """What every latent-space method shares: windows, the WAE, time-stepping and the optimiser."""

    # windows (section 4.2, the authors' config.json)
    context: int = 30                      # past full-body frames read (1 s at 30 fps)
    horizon: int = 12                      # frames after the past window trained on (0.4 s): the largest delay served
    stride: int = 3                        # frames between training windows (authors: 3)
    # WAE (section 3.1)
    latent: int = 16                       # latent size (paper: 64)
    wae_encoder: tuple[int, ...] = (32, 32)   # GCN block widths
    wae_decoder: tuple[int, ...] = (64, 64)   # hidden widths of the 3-layer MLP decoder
    mmd_weight: float = 0.1                # authors' MMD weight (reconstruction weight 1)
    consistency_weight: float = 0.01       # authors' encoder-decoder consistency weight
    wae_steps: int = 300                   # optimisation steps when epochs == 0
    wae_batch: int = 128
    # variational time-stepping (section 3.2)
    dim: int = 32                          # Transformer width (paper: 256)
    heads: int = 2
    blocks: int = 1                        # encoder and decoder blocks each
    flows: int = 3                         # planar, coupling, planar (the authors' flow)
    ts_steps: int = 150
    ts_weights: tuple[float, float, float] = (0.001, 0.1, 100.0)  # NLL, soft-DTW, MSE (authors' assimilation weights)
    mse_frames: int = 3                    # MSE on the first 3 predicted frames (100 ms), as the authors' code
    sdtw_gamma: float = 0.01               # soft-DTW smoothing (m²; the costs are squared pose distances)
    # optimiser and data (authors: Adam with AMSGrad, lr 5e-4, batch 64, dropout 0.2, augmentation on)
    batch: int = 32
    lr: float = 5e-4
    epochs: int = 0                        # > 0: every stage trains this many passes instead of its *_steps
    dropout: float = 0.0
    augment: bool = True                   # rotation about the vertical, scale 0.8-1.2, 1 mm noise
    threads: int = 1                       # torch threads in fit/predict (0: torch's default); small nets run
                                           # fastest on one, and a shared machine does not oversubscribe

    def __post_init__(self) -> None:
        _check(self)

    @classmethod
    def full(cls, **overrides: Any) -> "LatentConfig":
        """The paper's sizes; ``overrides`` replace single fields."""
        values = dict(latent=64, wae_encoder=(512, 256), wae_decoder=(256, 256), dim=256, heads=4, blocks=2,
                      batch=64, wae_batch=64, epochs=30, dropout=0.2, threads=0)
        values.update(getattr(cls, "_FULL", {}))
        values.update(overrides)
        return cls(**values)


def _check(cfg: LatentConfig) -> None:
    name = type(cfg).__name__
    for f in fields(cfg):  # JSON round trips give lists: store tuples
        if isinstance(getattr(cfg, f.name), list):
            object.__setattr__(cfg, f.name, tuple(getattr(cfg, f.name)))
    for key in _INTS + ("flows", "ts_steps", "mse_frames", "epochs", "threads"):
        value = getattr(cfg, key)
        low = 0 if key in ("flows", "ts_steps", "epochs", "threads") else 1
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise ConfigError(f"{name}.{key} must be an integer >= {low}, got {value!r}")
    for key in ("wae_encoder", "wae_decoder") + (("obs_widths",) if hasattr(cfg, "obs_widths") else ()):
        value = getattr(cfg, key)
        if not value or not all(isinstance(v, int) and v >= 1 for v in value):
            raise ConfigError(f"{name}.{key} must be a non-empty tuple of positive ints, got {value!r}")
    if (2 * cfg.latent) % cfg.heads or cfg.dim % cfg.heads:
        raise ConfigError(f"{name}: heads ({cfg.heads}) must divide dim ({cfg.dim}) and 2 x latent "
                          f"({2 * cfg.latent})")
    for key in ("mmd_weight", "consistency_weight", "sdtw_gamma", "lr"):
        value = getattr(cfg, key)
        if not isinstance(value, (int, float)) or not value >= 0 or (key in ("sdtw_gamma", "lr") and value == 0):
            raise ConfigError(f"{name}.{key} must be a {'positive' if key in ('sdtw_gamma', 'lr') else 'non-negative'}"
                              f" number, got {value!r}")
    for key in ("ts_weights", "assim_weights"):
        value = getattr(cfg, key, (0.0, 0.0, 0.0))
        if len(value) != 3 or not all(isinstance(v, (int, float)) and v >= 0 for v in value):
            raise ConfigError(f"{name}.{key} must be three non-negative weights (NLL, soft-DTW, MSE), got {value!r}")
    if not 0 <= cfg.dropout < 1:
        raise ConfigError(f"{name}.dropout must be in [0, 1), got {cfg.dropout!r}")


@dataclass(frozen=True, slots=True)
class DLSAMConfig(LatentConfig):
    """The initial D-LSAM design (section 3.3): sequential predict-then-correct per missing frame."""

    obs_widths: tuple[int, ...] = (32, 32)     # GCN widths of the observation model (authors: 512, 256)
    assim_steps: int = 150
    assim_weights: tuple[float, float, float] = (0.001, 0.1, 100.0)  # NLL, soft-DTW, MSE (authors' code)

    _FULL = {"obs_widths": (512, 256)}

    def __post_init__(self) -> None:
        _check(self)
        if self.assim_steps < 0:
            raise ConfigError(f"DLSAMConfig.assim_steps must be >= 0, got {self.assim_steps!r}")


@dataclass(frozen=True, slots=True)
class DLSAMM4Config(LatentConfig):
    """Method 4 (section 5.2.4). It has no time-stepping model: the ts_* fields are unused."""

    obs_widths: tuple[int, ...] = (32, 32)
    m4_blocks: int = 1                          # (observation, past) cross-attention pairs (authors: 1)
    assim_steps: int = 300
    assim_weights: tuple[float, float, float] = (0.1, 1.0, 1.0)    # the authors' V4 weights

    _FULL = {"obs_widths": (512, 256)}

    def __post_init__(self) -> None:
        _check(self)
        if self.assim_steps < 0 or self.m4_blocks < 1:
            raise ConfigError(f"DLSAMM4Config needs assim_steps >= 0 and m4_blocks >= 1, got "
                              f"{self.assim_steps!r} and {self.m4_blocks!r}")


@dataclass(frozen=True, slots=True)
class DLSPFConfig(LatentConfig):
    """D-LSPF (section 4.2's baseline): particles in the latent, weights and soft resampling."""

    particles: int = 32                  # particles per output frame (Mücke et al. use tens to hundreds)
    init_std: float = 0.1                # latent units: spread of the particles around the newest delayed frame
    obs_std: float | None = None         # metres per axis; None: hypot(stream noise, WAE reconstruction RMSE)
    temperature: float = 0.5             # Gumbel-softmax temperature of the soft resampling

    _FULL = {"particles": 100}

    def __post_init__(self) -> None:
        _check(self)
        if not isinstance(self.particles, int) or self.particles < 1:
            raise ConfigError(f"DLSPFConfig.particles must be a positive integer, got {self.particles!r}")
        for key in ("init_std", "temperature") + (("obs_std",) if self.obs_std is not None else ()):
            value = getattr(self, key)
            if not isinstance(value, (int, float)) or not value > 0:
                raise ConfigError(f"DLSPFConfig.{key} must be a positive number, got {value!r}")
