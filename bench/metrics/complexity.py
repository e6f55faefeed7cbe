"""Model size and compute: parameter count and FLOPs of a torch module at one input shape.

FLOPs come from ``torch.utils.flop_counter.FlopCounterMode``, which counts **2 FLOPs per multiply-accumulate**
(a ``(m, k) @ (k, n)`` matmul is ``2·m·k·n``) and only the operators it has formulas for: matmuls, convolutions,
attention, and their backward passes. Element-wise work (activations, normalisation, softmax, additions) is not
counted. Many papers (e.g. the "GFLOPs" of HRNet-style tables) report MACs under the name FLOPs; divide
:func:`count_flops` by 2 to compare with those, and say so in the table.

torch is imported inside the functions: importing this module must not pull torch into processes that never
count anything (the CLI, the numpy-only baselines).
"""

from __future__ import annotations

from typing import Any, Sequence

from bench.core.errors import MetricError

__all__ = ["count_params", "count_flops", "complexity"]


def _check_module(module: Any) -> None:
    import torch

    if not isinstance(module, torch.nn.Module):
        raise MetricError(f"expected a torch.nn.Module, got {type(module).__name__}")


def count_params(module: Any, *, trainable_only: bool = False) -> int:
    """Number of parameters (elements) of ``module``; shared parameters are counted once (``parameters()``)."""
    _check_module(module)
    return int(sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only))


def _inputs(input_shape: Sequence[int] | Sequence[Sequence[int]]) -> tuple[Any, ...]:
    import torch

    shapes = list(input_shape)
    if not shapes:
        raise MetricError("expected an input shape such as (1, 3, 256, 192), got an empty shape")
    # One shape (ints) or several shapes (one per positional input).
    if all(isinstance(d, int) for d in shapes):
        shapes = [shapes]
    out = []
    for shape in shapes:
        if isinstance(shape, int) or not all(isinstance(d, int) and d > 0 for d in shape):
            raise MetricError(f"expected input shapes of positive ints, got {input_shape!r}")
        out.append(torch.zeros(tuple(shape)))
    return tuple(out)


def count_flops(module: Any, input_shape: Sequence[int] | Sequence[Sequence[int]]) -> int:
    """FLOPs (2 × MACs) of one forward pass of ``module`` on zeros of ``input_shape``, batch included.

    ``input_shape``: one shape, e.g. ``(1, 3, 256, 192)``, or a sequence of shapes for a module with several
    positional inputs. Runs under ``torch.no_grad()`` in eval mode (dropout/batch-norm behave as at test time);
    every submodule's own training flag is restored afterwards (``module.train(flag)`` would instead impose the
    wrapper's flag on all of them, e.g. put a trained network in training mode through a fresh wrapper).
    """
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    _check_module(module)
    inputs = _inputs(input_shape)
    modes = [(m, m.training) for m in module.modules()]
    module.eval()
    try:
        counter = FlopCounterMode(display=False)
        with torch.no_grad(), counter:
            module(*inputs)
    except Exception as exc:  # the module rejected the shape: say which shape, not a torch traceback
        raise MetricError(f"forward pass at input shape {input_shape!r} failed: {type(exc).__name__}: {exc}") from None
    finally:
        for m, flag in modes:
            m.training = flag
    return int(counter.get_total_flops())


def complexity(module: Any, input_shape: Sequence[int] | Sequence[Sequence[int]]) -> dict[str, float]:
    """``{"params": ..., "flops": ...}`` as ``RunRecord.complexity`` stores them (FLOPs = 2 × MACs)."""
    return {"params": float(count_params(module)), "flops": float(count_flops(module, input_shape))}
