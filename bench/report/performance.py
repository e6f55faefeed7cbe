"""The benchmark figures of one ``make bench`` run: stored with their provenance, rendered into the README.

``benchmarks/conftest.py`` collects each benchmark's figures (a value, its unit, the goal and floor it is held
to, the reference it is measured against) and growth tables (time against size); ``write_run`` stores them in
``leaderboards/performance.json`` with the machine, the library versions and the git commit of the run.
``render`` turns that file into the README's Performance section, which sits between
``<!-- performance -->`` and ``<!-- /performance -->``; ``python -m bench.report.performance`` rewrites the
section (``--check``: exit 1 when it differs, which tests/test_readme.py asserts never happens).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

from bench.core import safe_io
from bench.core.errors import ConfigError
from bench.core.files import atomic_write_bytes
from bench.core.paths import LEADERBOARDS, REPO_ROOT
from bench.core.provenance import git_state, package_versions
from bench.report.latency_gate import fingerprint

__all__ = ["DEFAULT_PERFORMANCE", "write_run", "load", "merge", "render", "update_readme", "SECTIONS"]

DEFAULT_PERFORMANCE = LEADERBOARDS / "performance.json"
SCHEMA_VERSION = 1
START, END = "<!-- performance -->", "<!-- /performance -->"
# Section order and titles in the README; a figure names its section by key.
SECTIONS = {
    "scoring": "Scoring",
    "readers": "Dataset readers",
    "action": "Action recognition",
    "fusion": "One real-time fusion step (batch 1, one thread)",
    "vision": "Vision models (one forward pass, batch 1, one thread, full configs, untrained weights)",
    "video": "Dense trajectories",
    "harness": "The harness itself",
    "other": "Other",
}
_PACKAGES = ("numpy", "torch", "scipy", "orjson", "msgspec", "pycocotools", "faster-coco-eval", "mediapipe")


def write_run(path: str | os.PathLike, figures: dict[str, dict], tables: dict[str, dict], *,
              argv: Sequence[str] = ()) -> None:
    sha, dirty = git_state()
    data = {
        "schema_version": SCHEMA_VERSION,
        "command": "python -m pytest " + " ".join(str(a) for a in argv),
        "finished_at": datetime.now(timezone.utc).replace(microsecond=0).isoformat(),
        "git_commit": sha, "git_dirty": dirty,
        "machine": {**fingerprint(), "packages": package_versions(_PACKAGES)},
        "figures": figures, "tables": tables,
    }
    atomic_write_bytes(Path(path), (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())


def load(path: str | os.PathLike = DEFAULT_PERFORMANCE) -> dict:
    path = Path(path)
    data = safe_io.read_json(path, error=safe_io.file_error(ConfigError))
    if not isinstance(data, dict) or data.get("schema_version") != SCHEMA_VERSION:
        raise ConfigError(f"{path}: expected a performance file of schema_version {SCHEMA_VERSION} "
                          f"(written by `make bench`)")
    for key in ("figures", "tables", "machine"):
        if not isinstance(data.get(key), dict):
            raise ConfigError(f"{path}: key {key!r}: expected an object")
    for name, fig in data["figures"].items():
        if not isinstance(fig, dict) or not isinstance(fig.get("value"), (int, float)) or not isinstance(
                fig.get("unit"), str) or fig.get("section") not in SECTIONS:
            raise ConfigError(f"{path}: figures.{name}: expected value (number), unit (text) and a section of "
                              f"{', '.join(SECTIONS)}")
    return data


def merge(paths: Sequence[Path]) -> dict:
    """One run from the parts ``make bench`` writes (one process per benchmark file, so no file's threads or heap
    slow the next): the same code and machine in every part, figures and tables together."""
    parts = [(p, load(p)) for p in paths]
    if not parts:
        raise ConfigError("no benchmark figures to merge (did every benchmark skip?)")
    first_path, first = parts[0]
    out = {**first, "figures": {}, "tables": {}, "command": "make bench: " + "; ".join(d["command"] for _, d in parts)}
    for path, d in parts:
        for key in ("git_commit", "git_dirty", "machine"):
            if d.get(key) != first.get(key):
                raise ConfigError(f"{path}: {key} differs from {first_path}'s; expected parts of one run")
        for kind in ("figures", "tables"):
            twice = set(out[kind]) & set(d[kind])
            if twice:
                raise ConfigError(f"{path}: {kind} {sorted(twice)[0]!r} is stated by another part too")
            out[kind].update(d[kind])
        out["finished_at"] = max(out["finished_at"], d["finished_at"])
    return out


def _num(value: float) -> str:
    """Three significant digits, no exponent: 0.0412, 1.23, 42.9, 1230."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    digits = max(0, 2 - int(math.floor(math.log10(abs(value)))))
    return f"{value:,.{digits}f}"


def _size(value: float) -> str:
    """A table's size: whole numbers as they are (10, 1,000), others to three significant digits."""
    return f"{int(value):,}" if float(value).is_integer() else _num(value)


def _with_unit(value: float | None, unit: str) -> str:
    if value is None:
        return ""
    return f"{_num(value)}x" if unit == "x" else f"{_num(value)} {unit}"


def _met(fig: dict) -> str:
    goal = fig.get("goal")
    if goal is None:
        return ""
    ok = fig["value"] >= goal if fig["better"] == "higher" else fig["value"] <= goal
    return "yes" if ok else "**no**"


def _goal(fig: dict) -> str:
    if fig.get("goal") is None:
        return ""
    return ("≥ " if fig["better"] == "higher" else "≤ ") + _with_unit(fig["goal"], fig["unit"])


def render(data: dict) -> str:
    """The README's Performance section body (markdown) for one stored run."""
    m = data["machine"]
    commit = (data.get("git_commit") or "unknown")[:7] + (" (uncommitted changes)" if data.get("git_dirty") else "")
    lines = [START,
             "<!-- generated from leaderboards/performance.json by `python -m bench.report.performance`: "
             "edit the benchmarks, not this block -->",
             f"One run of `make bench` on {m['cpu']} x {m['cpu_count']} (Python {m['python']}), code {commit}, "
             f"finished {data['finished_at']}. A ratio is the reference's time over ours (ours faster by); each "
             f"benchmark asserts the outputs agree and fails below its floor.", ""]
    for section, title in SECTIONS.items():
        figs = [(k, f) for k, f in data["figures"].items() if f["section"] == section]
        tabs = [(k, t) for k, t in data["tables"].items() if t["section"] == section]
        if not figs and not tabs:
            continue
        lines += [f"**{title}**", ""]
        if figs:
            lines += ["| what | ours | against | goal | met | floor |", "|---|---|---|---|---|---|"]
            for _, f in figs:
                lines.append(f"| {f['what']} | {_with_unit(f['value'], f['unit'])} | {f.get('reference') or ''} | "
                             f"{_goal(f)} | {_met(f)} | {_with_unit(f.get('floor'), f['unit'])} |")
            lines.append("")
        for _, t in tabs:
            head = " | ".join(_size(s) for s in t["sizes"])
            cells = " | ".join(_num(1000 * s) for s in t["seconds"])
            lines += [f"{t['what']} (expected {t['growth']}; measured exponent {t['exponent']:.2f}):", "",
                      f"| {t['size']} | {head} |", "|---" * (len(t["sizes"]) + 1) + "|",
                      f"| ms | {cells} |", ""]
    lines.append(END)
    return "\n".join(lines)


def update_readme(readme: Path, data: dict) -> bool:
    """Rewrite the README's performance block from ``data``; True when it changed."""
    text = readme.read_text(encoding="utf-8")
    pattern = re.compile(re.escape(START) + r".*?" + re.escape(END), flags=re.S)
    if not pattern.search(text):
        raise ConfigError(f"{readme}: no {START} ... {END} block to fill")
    new = pattern.sub(lambda _: render(data), text, count=1)
    if new == text:
        return False
    atomic_write_bytes(readme, new.encode("utf-8"))
    return True


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.report.performance",
                                 description="Fill the README's Performance section from a `make bench` run.")
    ap.add_argument("performance", nargs="?", type=Path, default=DEFAULT_PERFORMANCE,
                    help="the run's figures (default: leaderboards/performance.json)")
    ap.add_argument("--readme", type=Path, default=REPO_ROOT / "README.md", help="default: the repository's")
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 when the section differs")
    ap.add_argument("--merge", nargs="+", type=Path, metavar="PART",
                    help="first merge these parts of one run (one per benchmark file) into PERFORMANCE")
    args = ap.parse_args(argv)
    try:
        if args.merge:
            atomic_write_bytes(args.performance, (json.dumps(merge(args.merge), indent=2, sort_keys=True)
                                                  + "\n").encode())
            print(f"{args.performance}: {len(args.merge)} parts merged")
        data = load(args.performance)
        if args.check:
            text = args.readme.read_text(encoding="utf-8")
            same = render(data) in text
            print(f"{args.readme}: performance section {'matches' if same else 'differs from'} {args.performance}")
            return 0 if same else 1
        changed = update_readme(args.readme, data)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.readme}: performance section {'rewritten' if changed else 'unchanged'} from {args.performance}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
