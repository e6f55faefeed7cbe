"""Helpers of the text-reader tests (CAD-60, KARD): numbers spelled as writers spell them, and a reader's outcome."""

from __future__ import annotations

import random
from typing import Callable, Sequence

from bench.core.errors import DatasetError


def spell_number(r: random.Random, odd: Sequence[str], scales: tuple[int, int] = (-6, 6)) -> str:
    """A random number as some writer might spell it: an integer, fixed, %g, exponent or repr; one time in seven
    one of ``odd`` (the spellings particular to a format)."""
    x = r.gauss(0, 10.0 ** r.randint(*scales))
    kind = r.randrange(7)
    if kind == 0:
        return str(int(x))
    if kind == 1:
        return f"{x:.{r.randint(0, 9)}f}"
    if kind == 2:
        return f"{x:.{r.randint(1, 17)}g}"
    if kind == 3:
        return f"{x:.{r.randint(0, 8)}e}"
    if kind == 4:
        return repr(x)
    if kind == 5:
        return f"{x:.8g}"                       # the releases' float32 text
    return r.choice(odd)


def outcome(read: Callable, *args) -> tuple:
    """What a reader makes of its input: ("ok", shape, the array's bytes) or ("error", the message)."""
    try:
        values = read(*args)
    except DatasetError as exc:
        return "error", str(exc)
    return "ok", values.shape, values.tobytes()
