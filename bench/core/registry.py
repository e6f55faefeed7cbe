"""One small generic registry: a map from names to objects, with lazy built-ins.

Built-ins are ``{name: ("module:attr", "one-line description")}`` so that listing them imports nothing heavy;
the object is imported on first :meth:`Registry.get`. Third-party packages add entries through the
``bench.plugins`` entry-point group, loaded by the composition root :mod:`bench.run.plugins`.

>>> r: Registry[type] = Registry("widgets")
>>> @r.register("spanner", description="turns nuts")
... class Spanner: ...
>>> r.get("spanner") is Spanner
True
>>> r.get("spaner")
Traceback (most recent call last):
...
bench.core.errors.RegistryError: unknown widgets name 'spaner'; did you mean 'spanner'? (known: spanner)
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable, Generic, Iterator, TypeVar

from bench.core.errors import RegistryError, did_you_mean

__all__ = ["Entry", "Registry"]

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Entry:
    """One registered name: either a loaded object or a lazy ``"module:attr"`` target."""

    name: str
    description: str
    target: str | None = None  # "package.module:attr", imported on first get()
    obj: object | None = None


class Registry(Generic[T]):
    """A name → object map. Duplicate names are errors; unknown names suggest the closest known ones."""

    def __init__(self, kind: str, builtins: dict[str, tuple[str, str]] | None = None):
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._loaded: dict[str, T] = {}
        for name, (target, description) in (builtins or {}).items():
            self._add(Entry(name=name, description=description, target=target))

    def _add(self, entry: Entry) -> None:
        if entry.name in self._entries:
            raise RegistryError(f"{self.kind} name {entry.name!r} is already registered "
                                f"(by {self._entries[entry.name].target or 'an object'}); choose another name")
        self._entries[entry.name] = entry

    def register(self, name: str, obj: T | None = None, *, description: str = "") -> Callable[[T], T]:
        """Register ``obj`` under ``name``; usable as a decorator when ``obj`` is omitted."""

        def deco(o: T) -> T:
            doc = description or (getattr(o, "__doc__", None) or "").strip().splitlines()[:1]
            desc = doc if isinstance(doc, str) else (doc[0] if doc else "")
            self._add(Entry(name=name, description=desc, obj=o))
            self._loaded[name] = o
            return o

        if obj is not None:
            deco(obj)
            return lambda o: o
        return deco

    def register_lazy(self, name: str, target: str, description: str = "") -> None:
        """Register ``"module:attr"`` under ``name`` without importing it."""
        if ":" not in target:
            raise RegistryError(f"lazy target for {self.kind} {name!r} must look like 'module:attr', got {target!r}")
        self._add(Entry(name=name, description=description, target=target))

    def get(self, name: str) -> T:
        """The object registered as ``name``, importing it if it is a lazy built-in."""
        if name in self._loaded:
            return self._loaded[name]
        entry = self._entries.get(name)
        if entry is None:
            raise RegistryError(self._unknown(name))
        module_name, _, attr = entry.target.partition(":")  # type: ignore[union-attr]
        try:
            module = importlib.import_module(module_name)
            obj = getattr(module, attr)
        except ImportError as exc:
            raise RegistryError(f"{self.kind} {name!r} needs a package that is not installed ({exc.name}); "
                                f"install the extra that brings it, e.g. pip install 'hri-bench[{_extra_for(exc.name)}]'") from exc
        except AttributeError as exc:
            raise RegistryError(f"{self.kind} {name!r} points at {entry.target!r}, which does not exist") from exc
        self._loaded[name] = obj
        return obj

    def _unknown(self, name: str) -> str:
        known = sorted(self._entries)
        return f"unknown {self.kind} name {name!r}{did_you_mean(name, known)} (known: {', '.join(known)})"

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(sorted(self._entries))

    def names(self) -> list[str]:
        return list(self)

    def entries(self) -> list[Entry]:
        """All entries, sorted by name, without importing anything."""
        return [self._entries[n] for n in sorted(self._entries)]


def _extra_for(module: str | None) -> str:
    return {"torch": "torch", "cv2": "vision", "mediapipe": "vision", "mcap": "mcap", "ray": "ray"}.get(
        (module or "").split(".")[0], "dev")
