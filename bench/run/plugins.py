"""The composition root: third-party packages add datasets, methods and metrics through entry points.

Each entry point of the ``bench.plugins`` group names a callable ``register(datasets, methods, metrics)`` that
receives the three registries and registers into them. The run layer (runner, grid, CLI) calls
:func:`load_plugins` before it looks a name up; this is the one module that holds all three registries.
"""

from __future__ import annotations

from importlib import metadata

from bench.core.errors import RegistryError
from bench.datasets.registry import datasets
from bench.methods.registry import methods
from bench.metrics.registry import metrics

__all__ = ["ENTRY_POINT_GROUP", "load_plugins", "registries", "reset_plugins_for_tests"]

ENTRY_POINT_GROUP = "bench.plugins"

_loaded = False


def registries() -> dict:
    """The three registries by the names ``bench ls`` uses, plugins loaded."""
    load_plugins()
    return {"datasets": datasets, "methods": methods, "metrics": metrics}


def load_plugins() -> None:
    """Load every ``bench.plugins`` entry point once."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            hook = ep.load()
        except Exception as exc:  # a broken plugin must not take the harness down silently
            raise RegistryError(f"plugin {ep.name!r} ({ep.value}) failed to import: {exc}") from exc
        if not callable(hook):
            raise RegistryError(f"plugin {ep.name!r} ({ep.value}) must be a callable taking "
                                f"(datasets, methods, metrics), got {type(hook).__name__}")
        hook(datasets, methods, metrics)


def reset_plugins_for_tests() -> None:
    """Forget that plugins were loaded (tests that install a fake plugin call this)."""
    global _loaded
    _loaded = False
