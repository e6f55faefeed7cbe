"""Lowered SIMD dispatch: the environment that makes numpy, torch and OpenCV run the kernels of an older CPU.

numpy, torch and OpenCV choose SIMD kernels at run time from the CPU they find, so the same code can round
differently on another machine. These variables reproduce a lower level on this one (in a new process: they
are read at import), which is how the tests check that what the harness hashes does not depend on the CPU.
"""

from __future__ import annotations

import os

__all__ = ["lowered_dispatch_env", "dispatch_summary"]


def _numpy_dispatched() -> list[str]:
    """numpy's run-time dispatch targets that this CPU has, above the build's baseline (disabling a baseline
    feature is an error)."""
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy 1.x
        from numpy.core import _multiarray_umath as mu  # type: ignore[no-redef]
    found = {k for k, v in mu.__cpu_features__.items() if v}
    return [f for f in mu.__cpu_dispatch__ if f in found and f not in mu.__cpu_baseline__]


def lowered_dispatch_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """``base`` (default ``os.environ``) with every dispatched numpy feature disabled, torch at its ``default``
    capability and OpenCV without its AVX paths."""
    env = dict(os.environ if base is None else base)
    disabled = _numpy_dispatched()
    if disabled:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(disabled)
    env["ATEN_CPU_CAPABILITY"] = "default"
    env["OPENCV_CPU_DISABLE"] = "AVX2,FMA3,FP16,AVX"
    return env


def dispatch_summary() -> dict[str, object]:
    """What this process dispatches to: numpy's features in use above the baseline, and torch's capability."""
    out: dict[str, object] = {"numpy_dispatch": _numpy_dispatched()}
    try:
        import torch

        out["torch_capability"] = torch.backends.cpu.get_cpu_capability()
    except ImportError:
        out["torch_capability"] = None
    return out
