"""The one progress-bar factory: description, bar, done of total, elapsed."""

from __future__ import annotations

from contextlib import nullcontext

__all__ = ["progress_bar"]


def progress_bar(enabled: bool = True, *, console=None):
    """A transient rich progress bar when ``enabled``, else a null context that yields ``None``.

    Given a ``console``, the bar draws on it and stays silent when it is not a terminal (piped output).
    """
    if not enabled:
        return nullcontext(None)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=console, transient=True, disable=console is not None and not console.is_terminal)
