"""The exception tree of hri-bench.

Every error a user can cause is a :class:`BenchError`; its message says what was expected, what was found,
and where (file and line when there is one). The CLI prints ``str(error)`` on one line and exits 2.

    BenchError
    ├── DatasetError    bad or missing data files (names the file and line)
    ├── MethodError     a method failed or returned predictions of the wrong shape
    ├── MetricError     inputs a metric cannot score (wrong shapes, unknown protocol)
    ├── ConfigError     bad options, unknown config keys, unknown split or task
    ├── RegistryError   unknown or duplicate registered names ("did you mean ...")
    └── StoreError      an unreadable or inconsistent results store
"""

from __future__ import annotations

from os import PathLike
from typing import Iterable

__all__ = [
    "did_you_mean",
    "BenchError",
    "ConfigError",
    "DatasetError",
    "MethodError",
    "MetricError",
    "RegistryError",
    "StoreError",
]


class BenchError(Exception):
    """Base class of every error hri-bench raises on purpose."""


class DatasetError(BenchError):
    """A dataset file is missing or malformed.

    ``DatasetError("expected 171 numbers, found 170", path="a.txt", line=12)`` renders as
    ``a.txt:12: expected 171 numbers, found 170``.
    """

    def __init__(self, message: str, *, path: str | PathLike[str] | None = None, line: int | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        where = ""
        if self.path is not None:
            where = self.path if line is None else f"{self.path}:{line}"
            where += ": "
        super().__init__(where + message)


class MethodError(BenchError):
    """A method could not fit or predict, or returned predictions that do not fit the task."""


class MetricError(BenchError):
    """A metric was given inputs it cannot score."""


class ConfigError(BenchError):
    """An option, config key, split or task name is not valid."""


class RegistryError(BenchError):
    """A registered name is unknown or registered twice."""


class StoreError(BenchError):
    """The results store holds a record that cannot be read or does not match its key."""


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the known names closest to ``name``, or ``""`` when none is close.

    >>> did_you_mean("smoek", ["default", "smoke", "full"])
    "; did you mean 'smoke'?"
    """
    import difflib

    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.5)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
