"""Small helpers shared by the command groups: the console, escaping, paths and number arguments."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.core.errors import ConfigError


def new_console():
    """The console the commands print on. Piped (not a terminal) and with no ``COLUMNS`` set, it is 200 wide, so
    tables keep every column and nothing is cut; in a terminal, the terminal's width."""
    import os

    from rich.console import Console

    console = Console(highlight=False)
    if not console.is_terminal and not os.environ.get("COLUMNS"):
        return Console(highlight=False, width=200)
    return console


def escape(text: str) -> str:
    """Text shown in a rich table verbatim ("[ekf]" is not markup)."""
    from rich.markup import escape as _escape

    return _escape(text)


def rel_path(path: Path) -> str:
    import os

    rel = os.path.relpath(path)
    return rel if not rel.startswith("..") else str(path)


def numbers(text: str, flag: str, kind: type = float) -> tuple:
    """``"0.1,0.2"`` -> ``(0.1, 0.2)`` (empty entries skipped); a bad entry is a user error naming ``flag``."""
    try:
        return tuple(kind(v) for v in text.split(",") if v.strip())
    except ValueError:
        what = "integers" if kind is int else "numbers"
        raise ConfigError(f"{flag} takes comma-separated {what}, got {text!r}") from None


def seed_arg(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def seed_list(text: str, flag: str = "--seeds") -> list[int]:
    """``"0,1,2"`` -> ``[0, 1, 2]``: non-negative integers, at least one, no repeats."""
    values = numbers(text, flag, int)
    if not values:
        raise ConfigError(f"{flag} takes comma-separated integers >= 0, got {text!r}")
    if any(v < 0 for v in values) or len(set(values)) != len(values):
        raise ConfigError(f"{flag} takes distinct integers >= 0, got {text!r}")
    return list(values)


def check_store_path(text: str | None) -> str | None:
    if text is not None and not text.strip():
        raise ConfigError("--store expects a folder path, got an empty string")
    return text


def record_store(paths, store: str | None) -> str | None:
    """The store to read record files from: the folder above their ``records/`` (one store for all of them),
    else ``--store``. A record file of another store than the ``--store`` given is an error."""
    owners = {Path(p).resolve().parent.parent for p in paths
              if Path(p).is_file() and Path(p).resolve().parent.name == "records"}
    if len(owners) > 1:
        raise ConfigError(f"the records given are in {len(owners)} stores ({', '.join(map(str, sorted(owners)))}); "
                          "give the records of one store at a time")
    if not owners:
        return store
    own = owners.pop()
    if store is not None and Path(store).resolve() != own:
        raise ConfigError(f"{paths[0]} is a record of the store {own}, not of --store {store}; drop --store or give "
                          "cell names")
    return str(own)


def named_records(store, records) -> list[Path]:
    """The record files named on the command line as paths, each checked to be a record of ``store`` (one error
    line naming the first that is not)."""
    from bench.core.errors import ConfigError

    paths = [Path(p) for p in records]
    for path in paths:
        if store.get(path.stem) is None:
            raise ConfigError(f"no record {path.stem} in store {rel_path(store.root)} (pass --store DIR)")
    return paths


def print_json(obj: object) -> None:
    """``--json``: one JSON document on stdout, for scripts (paths and other objects as strings)."""
    import json
    import sys
    from dataclasses import asdict, is_dataclass

    def plain(o):
        if is_dataclass(o) and not isinstance(o, type):
            return asdict(o)
        return str(o)

    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=True, default=plain, allow_nan=False) + "\n")


def json_flag(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of tables (for scripts)")
