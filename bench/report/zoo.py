"""The zoo's training-curve plot: loss per step (log scale, with a running mean) and the learning rate."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from bench.report.plots import pyplot, save_png

__all__ = ["curve_png"]


def curve_png(curve_csv: Path, out: Path, title: str) -> Path:
    """Draw ``curve_csv`` (step, loss, lr, wall_s as ``bench train`` writes it) into ``out``."""
    with open(curve_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    step = np.array([int(r["step"]) for r in rows])
    loss = np.array([float(r["loss"]) for r in rows])
    lr = np.array([float(r["lr"]) for r in rows])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(step, loss, lw=0.5, alpha=0.35, color="tab:blue", label="loss per step")
    k = max(1, len(loss) // 50)
    if len(loss) >= k:
        run = np.convolve(loss, np.ones(k) / k, mode="valid")
        ax.plot(step[k - 1:], run, lw=1.5, color="tab:blue", label=f"running mean ({k} steps)")
    if (loss > 0).all():
        ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("training loss")
    ax.set_title(title, fontsize=9)
    ax2 = ax.twinx()
    ax2.plot(step, lr, lw=1.0, color="tab:orange", label="learning rate")
    ax2.set_ylabel("learning rate")
    ax2.set_yscale("log")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=7, frameon=False, loc="upper center",
              bbox_to_anchor=(0.5, -0.16), ncol=3)
    return save_png(fig, out)
