"""Leaderboard plots (PNG), drawn from the store's DataFrame and records only, deterministically.

Every function takes the rows of one (task, dataset) table and writes at most one PNG, returning its path (or
None when the table holds nothing to plot). Matplotlib runs headless (Agg) and writes no timestamp, so the
same store gives the same bytes.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["PLOTTERS", "draw_all"]

_DELAY = re.compile(r"^mpjpe@(\d+)ms$")


def _pyplot():
    os.environ.setdefault("MPLCONFIGDIR", str(Path(os.environ.get("TMPDIR", "/tmp")) / "hri-bench-mpl"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "figure.dpi": 100, "savefig.dpi": 100, "svg.hashsalt": "hri-bench"})
    return plt


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", metadata={"Software": None}, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def mpjpe_vs_delay(rows, title: str, path: Path) -> Path | None:
    """Fusion: MPJPE (root-relative) against the full-body stream's delay, one line per method, 95% CI bars."""
    sub = rows[rows["metric"].str.match(_DELAY)]
    if sub.empty:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    for method, g in sorted(sub.groupby("method"), key=lambda kv: kv[0]):
        g = g.assign(delay=g["metric"].str.extract(_DELAY)[0].astype(int)).sort_values("delay")
        lo = (g["value"] - g["ci_low"]).to_numpy(dtype=float)
        hi = (g["ci_high"] - g["value"]).to_numpy(dtype=float)
        ax.errorbar(g["delay"], g["value"], yerr=np.vstack([lo, hi]), marker="o", capsize=3, label=method)
    ax.set_xlabel("full-body stream delay (ms)")
    ax.set_ylabel("MPJPE, root-relative (m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def primary_vs_latency(rows, title: str, path: Path, primary: str) -> Path | None:
    """Any task: the primary metric against latency p50 (log scale), one point per method."""
    sub = rows[(rows["metric"] == primary) & rows["latency_p50_ms"].notna()]
    if sub.empty:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    for r in sorted(sub.itertuples(), key=lambda r: r.method):
        ax.errorbar([r.latency_p50_ms], [r.value], yerr=[[r.value - r.ci_low], [r.ci_high - r.value]], marker="o",
                    capsize=3, label=r.method)
    ax.set_xscale("log")
    ax.set_xlabel("latency p50 of one real-time step (ms, log)")
    ax.set_ylabel(f"{primary} ({sub['unit'].iloc[0]})")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    return _save(fig, path)


PLOTTERS: dict[str, Callable] = {"mpjpe_vs_delay": mpjpe_vs_delay, "primary_vs_latency": primary_vs_latency}


def draw_all(df, out_dir: Path, primaries: dict[str, str]) -> dict[tuple[str, str], list[Path]]:
    """All plots for every (task, dataset) in ``df``; returns the written paths per table."""
    written: dict[tuple[str, str], list[Path]] = {}
    plots = out_dir / "plots"
    for (task, dataset), rows in sorted(df.groupby(["task", "dataset"]), key=lambda kv: kv[0]):
        slug = f"{task}__{dataset}"
        title = f"{task} on {dataset}"
        paths = []
        if task == "fusion":
            paths.append(mpjpe_vs_delay(rows, title, plots / f"{slug}__mpjpe_vs_delay.png"))
        paths.append(primary_vs_latency(rows, title, plots / f"{slug}__primary_vs_latency.png", primaries[task]))
        written[(task, dataset)] = [p for p in paths if p is not None]
    return written
