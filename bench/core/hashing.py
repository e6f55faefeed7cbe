"""Stable short hashes: sha256 of a JSON encoding (config, protocol and cache keys) or of bytes, as hex digits.

The results store keys its records by these strings (``config_hash``, ``protocol_hash``, ``inputs_hash``) and
the checkpoint cache names its files with them, so the encoding of a given call must never change. Callers
pass the :func:`json.dumps` options they have always used: ``sort_keys`` (default True) and ``default``
(default :class:`str`, which turns values JSON cannot encode, such as paths, into their text; ``None`` makes
them an error instead, as plain :func:`json.dumps`). Options are always left at json's defaults otherwise
(``", "`` and ``": "`` separators, ASCII escapes).

>>> stable_hash({"b": 1, "a": [1, 2]})
'3813f9409eb0'
>>> stable_hash({"b": 1, "a": [1, 2]}) == stable_hash({"a": [1, 2], "b": 1})
True
>>> stable_hash({"b": 1, "a": 2}, sort_keys=False) == stable_hash({"a": 2, "b": 1}, sort_keys=False)
False
>>> bytes_hash(b"action-inputs-v1")
'6416144d7e26'
>>> len(stable_hash([1], n=None)), len(bytes_hash(b"", n=16))
(64, 16)
"""

from __future__ import annotations

import hashlib
import json
from typing import Any, Callable

__all__ = ["canonical_json", "stable_hash", "bytes_hash"]


def canonical_json(obj: Any, *, sort_keys: bool = True, default: Callable[[Any], Any] | None = str) -> str:
    """The JSON text :func:`stable_hash` hashes: ``json.dumps(obj, sort_keys=sort_keys, default=default)``."""
    return json.dumps(obj, sort_keys=sort_keys, default=default)


def bytes_hash(data: bytes, n: int | None = 12) -> str:
    """The first ``n`` hex digits of the sha256 of ``data`` (``n=None``: all 64)."""
    digest = hashlib.sha256(data).hexdigest()
    return digest if n is None else digest[:n]


def stable_hash(obj: Any, n: int | None = 12, *, sort_keys: bool = True,
                default: Callable[[Any], Any] | None = str) -> str:
    """The first ``n`` hex digits (``n=None``: all 64) of the sha256 of ``obj``'s :func:`canonical_json` (UTF-8)."""
    return bytes_hash(canonical_json(obj, sort_keys=sort_keys, default=default).encode(), n)
