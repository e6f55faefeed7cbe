"""Paper 001's latent-space fusion methods: D-LSAM (initial design and Method 4) and D-LSPF.

Modules: ``wae`` (pose auto-encoder), ``flow`` (normalising flow), ``time_stepping`` (variational Transformer
forecaster), ``assimilation`` (the two assimilation networks), ``dlspf`` (the particle filter), ``training``
(the three stages), ``config`` and ``method`` (the harness classes). Importing this package loads no torch;
the classes below resolve on first access.
"""

from __future__ import annotations

__all__ = ["DLSAM", "DLSAMM4", "DLSAMM4Keep", "DLSPF", "DLSAMConfig", "DLSAMM4Config", "DLSPFConfig"]


def __getattr__(name: str):
    if name in ("DLSAM", "DLSAMM4", "DLSAMM4Keep", "DLSPF"):
        from bench.methods.dlsam import method

        return getattr(method, name)
    if name in ("DLSAMConfig", "DLSAMM4Config", "DLSPFConfig"):
        from bench.methods.dlsam import config

        return getattr(config, name)
    raise AttributeError(f"module 'bench.methods.dlsam' has no attribute {name!r}")
