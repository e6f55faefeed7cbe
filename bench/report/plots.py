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

__all__ = ["PLOTTERS", "draw_all", "pyplot", "save_png", "series_styles", "legend_outside"]

_DELAY = re.compile(r"^mpjpe@(\d+)ms$")


def pyplot():
    os.environ.setdefault("MPLCONFIGDIR", str(Path(os.environ.get("TMPDIR", "/tmp")) / "hri-bench-mpl"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "figure.dpi": 100, "savefig.dpi": 100, "svg.hashsalt": "hri-bench"})
    return plt


# tab20's dark shades, then its light ones: 20 distinguishable colours; with 12 markers every series of up to 20
# differs from every other in colour, and neighbours in the legend also in marker
_TAB20_ORDER = (*range(0, 20, 2), *range(1, 20, 2))
_MARKERS = ("o", "s", "D", "^", "v", "P", "*", "X", "h", "<", ">", "p")


def series_styles(labels) -> dict[str, dict[str, object]]:
    """A distinct ``{"color", "marker"}`` for each label, in order (stable: the same labels get the same styles)."""
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return {label: {"color": cmap(_TAB20_ORDER[i % 20]), "marker": _MARKERS[i % len(_MARKERS)]}
            for i, label in enumerate(labels)}


def legend_outside(ax, **kwargs):
    """The legend to the right of ``ax``, outside the data (savefig's tight box keeps it in the image)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7, frameon=False,
                     **kwargs)


def save_png(fig, path: Path) -> Path:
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
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    groups = sorted(sub.groupby("method"), key=lambda kv: kv[0])
    styles = series_styles([m for m, _ in groups])
    for method, g in groups:
        g = g.assign(delay=g["metric"].str.extract(_DELAY)[0].astype(int)).sort_values("delay")
        lo = (g["value"] - g["ci_low"]).to_numpy(dtype=float)
        hi = (g["ci_high"] - g["value"]).to_numpy(dtype=float)
        ax.errorbar(g["delay"], g["value"], yerr=np.vstack([lo, hi]), capsize=3, label=method, **styles[method])
    ax.set_xlabel("full-body stream delay (ms)")
    ax.set_ylabel("MPJPE, root-relative (m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    legend_outside(ax)
    return save_png(fig, path)


def primary_vs_latency(rows, title: str, path: Path, primary: str) -> Path | None:
    """Any task: the primary metric against latency p50 (log scale), one point per method."""
    sub = rows[(rows["metric"] == primary) & rows["latency_p50_ms"].notna()]
    if sub.empty:
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    points = sorted(sub.itertuples(), key=lambda r: r.method)
    styles = series_styles([r.method for r in points])
    for r in points:
        ax.errorbar([r.latency_p50_ms], [r.value], yerr=[[r.value - r.ci_low], [r.ci_high - r.value]], capsize=3,
                    label=r.method, **styles[r.method])
    ax.set_xscale("log")
    ax.set_xlabel("latency p50 of one real-time step (ms, log)")
    ax.set_ylabel(f"{primary} ({sub['unit'].iloc[0]})")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax)
    return save_png(fig, path)


def confusion_matrix(extras: dict, title: str, path: Path) -> Path | None:
    """Action: the confusion matrix a run stored in its extras (rows true, columns predicted), row-normalised."""
    labels, cm = extras.get("labels"), extras.get("confusion_matrix")
    if not labels or not cm:
        return None
    plt = pyplot()
    m = np.asarray(cm, dtype=float)
    norm = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
    n = len(labels)
    fig, ax = plt.subplots(figsize=(2.0 + 0.32 * n, 1.6 + 0.32 * n))
    im = ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    ax.set_xticks(range(n), labels, rotation=90, fontsize=7)
    ax.set_yticks(range(n), labels, fontsize=7)
    ax.set_xlabel("predicted class")
    ax.set_ylabel("true class")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="fraction of the true class")
    return save_png(fig, path)


def rmse_vs_epsilon(runs: list[tuple[str, dict]], title: str, path: Path) -> Path | None:
    """Joint angles: mean RMSE and detection rate against the confidence threshold (paper 002 Fig. 5)."""
    runs = [(m, e) for m, e in runs if e.get("rmse_vs_epsilon")]
    if not runs:
        return None
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8.0, 3.2))
    styles = series_styles([m for m, _ in runs])
    for method, e in runs:
        eps = np.asarray(e["epsilons"], dtype=float)
        rmse = np.asarray([np.nan if v is None else v for v in e["rmse_vs_epsilon"]["mean"]], dtype=float)
        rate = np.asarray([np.nan if v is None else v for v in e["detection_rate_vs_epsilon"]["mean"]], dtype=float)
        a1.plot(eps, rmse, ms=4, label=method, **styles[method])
        a2.plot(eps, rate, ms=4, label=method, **styles[method])
    a1.set_xlabel("confidence threshold epsilon (confidence, 0-1)")
    a1.set_ylabel("mean RMSE (deg)")
    a2.set_xlabel("confidence threshold epsilon (confidence, 0-1)")
    a2.set_ylabel("detection rate (fraction of frames)")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    legend_outside(a2)                     # one legend for both panels, beside the second
    fig.suptitle(title)
    return save_png(fig, path)


def accuracy_per_action(runs: list[tuple[str, dict]], title: str, path: Path) -> Path | None:
    """Tracking: accuracy per action (jump, spin, Thomas total spin, ...) for each method, as grouped bars."""
    runs = [(m, e["action_accuracy"]) for m, e in runs if isinstance(e.get("action_accuracy"), dict)]
    if not runs:
        return None
    actions = sorted({a for _, acc in runs for a in acc})
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(1.5 + 0.9 * len(actions), 3.2))
    width = 0.8 / len(runs)
    styles = series_styles([m for m, _ in runs])
    for i, (method, acc) in enumerate(runs):
        vals = [acc.get(a, {}).get("accuracy", np.nan) if isinstance(acc.get(a), dict) else acc.get(a, np.nan)
                for a in actions]
        ax.bar(np.arange(len(actions)) + i * width, np.asarray(vals, dtype=float), width, label=method,
               color=styles[method]["color"])
    ax.set_xticks(np.arange(len(actions)) + 0.4 - width / 2, actions, rotation=20)
    ax.set_xlabel("action")
    ax.set_ylabel("tracking accuracy (fraction)")
    ax.set_ylim(0, 1)
    ax.set_title(title)
    legend_outside(ax)
    return save_png(fig, path)


PLOTTERS: dict[str, Callable] = {"mpjpe_vs_delay": mpjpe_vs_delay, "primary_vs_latency": primary_vs_latency,
                                 "confusion_matrix": confusion_matrix, "rmse_vs_epsilon": rmse_vs_epsilon,
                                 "accuracy_per_action": accuracy_per_action}


def _file_part(label: str) -> str:
    """A method label ("skeleton-cnn [random-75-25]", "dlsam ← aistpp-sim") as a file-name part."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", label.replace("←", "from")).strip("-")


def draw_all(df, out_dir: Path, primaries: dict[str, str],
             extras: dict[str, tuple[str, str, str, dict]] | None = None) -> dict[tuple[str, str], list[Path]]:
    """All plots for every (task, dataset) in ``df``; ``extras`` maps a record name to (task, dataset, method,
    the record's extras). Returns the written paths per table."""
    written: dict[tuple[str, str], list[Path]] = {}
    plots = out_dir / "plots"
    extras = extras or {}
    for (task, dataset), rows in sorted(df.groupby(["task", "dataset"]), key=lambda kv: kv[0]):
        slug = f"{task}__{dataset}"
        title = f"{task} on {dataset}"
        runs = sorted(((m, e) for (t, d, m, e) in extras.values() if (t, d) == (task, dataset)), key=lambda r: r[0])
        paths = []
        if task == "fusion":
            paths.append(mpjpe_vs_delay(rows, title, plots / f"{slug}__mpjpe_vs_delay.png"))
        if task == "action":
            paths += [confusion_matrix(e, f"{m} on {dataset}", plots / f"{slug}__{_file_part(m)}__confusion.png")
                      for m, e in runs]
        if task == "joint-angles":
            paths.append(rmse_vs_epsilon(runs, title, plots / f"{slug}__rmse_vs_epsilon.png"))
        if task == "tracking":
            paths.append(accuracy_per_action(runs, title, plots / f"{slug}__accuracy_per_action.png"))
        paths.append(primary_vs_latency(rows, title, plots / f"{slug}__primary_vs_latency.png", primaries[task]))
        written[(task, dataset)] = [p for p in paths if p is not None]
    return written
