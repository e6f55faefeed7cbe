"""Early recognition (``bench early``): a stored action cell's accuracy when it must answer after seeing only the
first part of each sequence.

A robot that waits for the end of a gesture answers late; one that answers early may answer wrong. For each
fraction ``f`` of a grid (10 % steps by default) every test sequence is cut to its first ``ceil(f * T)`` frames
(:func:`bench.tasks.streaming.frame_subset`, the frame reader included) and the method, rebuilt as its cell made
it (:func:`bench.run.runner.rerunner`: each fold's model trained again on that fold's training side, complete
sequences), classifies the cut sequences; the task's metrics are computed on them. At fraction 1 the score is the
record's own (re-running reproduces the cell). The floor (``majority``, which ignores its input) is the same at
every fraction; ``reaches_offline_at`` is the first fraction at which the method's accuracy is within
``TOLERANCE`` of its own offline accuracy, ``above_floor_from`` the first at which it beats the floor.

Like the deadline curves it is an analysis: ``early_action.json`` (every curve with its provenance), the same
as CSV and one plot per dataset and split, under ``leaderboards/analysis/``; the store is not changed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from math import ceil
from pathlib import Path
from typing import Sequence

import numpy as np

from bench.core.errors import ConfigError
from bench.run.runner import rerunner
from bench.run.store import Store
from bench.report.deadline import curve_axes, floor_record, json_clean, plot_sets, row_label
from bench.tasks import task_impl
from bench.tasks.streaming import DEFAULT_FRACTIONS, frame_subset

__all__ = ["EarlyCurve", "DEFAULT_FRACTIONS", "TOLERANCE", "early_values", "early_curve", "write_outputs",
           "print_report", "markdown"]

TOLERANCE = 0.01          # within this of its offline value, the method "has recognised" at that fraction


@dataclass(frozen=True, slots=True)
class EarlyCurve:
    """One record's scores over the observed fractions (``values[metric][k]`` at ``fractions[k]``)."""

    record: str
    method: str                       # the leaderboard's row label
    task: str
    dataset: str
    split: str
    seed: int
    primary: str
    offline: float                    # the record's own primary value (the whole sequences)
    fractions: tuple[float, ...]
    values: dict[str, tuple[float, ...]]
    mean_frames: tuple[float, ...]    # mean frames seen per sequence at each fraction
    reaches_offline_at: float | None  # first fraction within TOLERANCE of the offline primary value
    floor: str | None = None
    floor_value: float | None = None  # the floor's primary value (it ignores its input: the same at every fraction)
    above_floor_from: float | None = None


def _prefix(n_frames: int, fraction: float) -> np.ndarray:
    return np.arange(min(n_frames, max(1, ceil(fraction * n_frames - 1e-9))))


def early_values(record, fractions: Sequence[float], *, data_root: str | Path | None = None
                 ) -> tuple[list[dict[str, float]], list[float]]:
    """The task's values (no CIs) of ``record``'s method on the first ``fraction`` of every test sequence, and
    the mean number of frames seen, per fraction (module doc)."""
    k = record.key
    task = task_impl(k.task)
    if not task.early:
        raise ConfigError(f"early recognition is for sequence labels (the action task), not {k.task}")
    episodes, predict = rerunner(record, data_root=data_root)
    values, frames = [], []
    for f in fractions:
        cut = [frame_subset(ep, _prefix(ep.num_frames, f)) for ep in episodes]
        values.append(task.values(episodes, predict(cut)))
        frames.append(float(np.mean([ep.num_frames for ep in cut])))
    return values, frames


def early_curve(record_path: Path, store: Store, fractions: Sequence[float] = DEFAULT_FRACTIONS, *,
                data_root: str | Path | None = None) -> EarlyCurve:
    """The early-recognition curve of one stored record (module doc)."""
    rec = store.get(Path(record_path).stem)
    if rec is None:
        raise ConfigError(f"no record {record_path} in store {store.root}")
    fr = tuple(float(x) for x in fractions)
    if not fr or any(not 0 < x <= 1 for x in fr) or list(fr) != sorted(set(fr)):
        raise ConfigError(f"fractions: expected increasing distinct numbers in (0, 1], got {list(fractions)}")
    k = rec.key
    primary = task_impl(k.task).spec.primary
    vals, frames = early_values(rec, fr, data_root=data_root)
    names = sorted({n for v in vals for n in v})
    values = {n: tuple(float(v.get(n, np.nan)) for v in vals) for n in names}
    offline = next((m.value for m in rec.metrics if m.name == primary), float("nan"))
    reach = next((x for x, v in zip(fr, values.get(primary, ())) if v >= offline - TOLERANCE), None)
    floor_rec = floor_record(rec, store)
    floor_value = above = None
    if floor_rec is not None:
        floor_value = next((m.value for m in floor_rec.metrics if m.name == primary), None)
        if floor_value is not None:
            above = next((x for x, v in zip(fr, values.get(primary, ())) if v > floor_value), None)
    return EarlyCurve(Path(record_path).stem, row_label(rec), k.task, k.dataset, k.split, k.seed, primary,
                      float(offline), fr, values, tuple(frames), reach,
                      row_label(floor_rec) if floor_rec is not None else None, floor_value, above)


def _plot(curves: Sequence[EarlyCurve], path: Path) -> Path | None:
    from bench.report.plots import legend_outside, save_png

    if not curves:
        return None
    fig, ax, styles = curve_axes(curves)
    for c in sorted(curves, key=lambda c: (c.method, c.seed)):
        lab = f"{c.method} (seed {c.seed})"
        ax.plot([100 * x for x in c.fractions], c.values.get(c.primary, ()), color=styles[lab]["color"],
                marker=styles[lab]["marker"], ms=3, lw=1, label=lab)
    for name, v in sorted({(c.floor, c.floor_value) for c in curves if c.floor_value is not None}):
        ax.axhline(v, color="grey", ls="--", lw=1, label=f"floor: {name}")
    c0 = curves[0]
    ax.set_xlabel("share of each sequence observed (%)")
    ax.set_ylabel(c0.primary)
    ax.set_xlim(0, 102)
    ax.set_title(f"{c0.task} on {c0.dataset} ({c0.split}): early recognition")
    ax.grid(alpha=0.3)
    legend_outside(ax)
    return save_png(fig, path)


def write_outputs(curves: Sequence[EarlyCurve], out_dir: Path, wall_time_s: float) -> list[Path]:
    """``early_action.json`` (provenance and every curve), ``early_action.csv`` (a row per record, fraction and
    metric) and ``early__action__<dataset>__<split>.png``, each written atomically; older plots removed."""
    import csv
    import io
    import json

    from bench.core.files import atomic_write_bytes
    from bench.core.provenance import collect

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"analysis": "early recognition (each method re-run on the first part of every test sequence)",
           "protocol": "bench.report.early", "tolerance": TOLERANCE, "provenance": collect(wall_time_s),
           "curves": [json_clean(asdict(c)) for c in curves]}
    js = out_dir / "early_action.json"
    atomic_write_bytes(js, (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["record", "method", "dataset", "split", "seed", "fraction", "metric", "value", "mean_frames"])
    for c in curves:
        for i, f in enumerate(c.fractions):
            for name in sorted(c.values):
                w.writerow([c.record, c.method, c.dataset, c.split, c.seed, f"{f:g}", name,
                            f"{c.values[name][i]:.6f}", f"{c.mean_frames[i]:.1f}"])
    cs = out_dir / "early_action.csv"
    atomic_write_bytes(cs, buf.getvalue().encode())
    return [js, cs, *plot_sets(curves, out_dir, "early__action", _plot)]


def _fraction(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


def _rows(curves) -> list[tuple[str, ...]]:
    def num(v):
        return "–" if v is None or not np.isfinite(v) else f"{v:.3f}"

    return [(c["method"], str(c["seed"]), num(c["offline"]), *(num(v) for v in c["values"].get(c["primary"], [])),
             _fraction(c["reaches_offline_at"]), _fraction(c["above_floor_from"]))
            for c in sorted(curves, key=lambda c: (c["method"], c["seed"]))]


def print_report(curves: Sequence[EarlyCurve], console) -> None:
    """One table per dataset and split: the primary metric offline and at each observed fraction."""
    from rich.table import Table

    groups: dict[tuple[str, str], list[dict]] = {}
    for c in curves:
        groups.setdefault((c.dataset, c.split), []).append(asdict(c))
    for (ds, split), cc in sorted(groups.items()):
        t = Table(title=f"action on {ds} ({split}): {cc[0]['primary']} against the share of each sequence observed")
        for col in ("method", "seed", "offline", *(f"{100 * x:.0f} %" for x in cc[0]["fractions"]),
                    "within 0.01 of offline from", "above the floor from"):
            t.add_column(col, justify="left" if col == "method" else "right")
        for row in _rows(cc):
            t.add_row(*row)
        console.print(t)


def markdown(task: str, analysis_dir: Path) -> str:
    """The leaderboard's early-recognition section of the action task from ``early_action.json`` (empty without
    it)."""
    import json

    from bench.report.text import md_table

    path = Path(analysis_dir) / "early_action.json"
    if task != "action" or not path.is_file():
        return ""
    doc = json.loads(path.read_text())
    curves = doc.get("curves", [])
    if not curves:
        return ""
    prov = doc.get("provenance", {})
    parts = ["#### Early recognition: action labels from the first part of each sequence\n\n"
             "Each method, rebuilt as its cell made it (trained again per fold on complete training sequences), "
             "classifies every test sequence cut to its first 10 %, 20 %, ... (`bench early`, "
             f"analysis/early_action.json: code {str(prov.get('git_sha', '?'))[:7]}, {prov.get('cpu', '?')}, "
             f"{prov.get('date', '?')}). \"Within {doc.get('tolerance', TOLERANCE):g} of offline from\" is the first "
             "share at which it is as accurate as on whole sequences; the floor (majority) ignores its input. "
             "Point comparisons, no paired test.\n"]
    groups: dict[tuple[str, str], list[dict]] = {}
    for c in curves:
        groups.setdefault((c["dataset"], c["split"]), []).append(c)
    for (ds, split), cc in sorted(groups.items()):
        cols = ("method", "seed", f"{cc[0]['primary']} (whole)", *(f"{100 * x:.0f} %" for x in cc[0]["fractions"]),
                "within tolerance from", "above the floor from")
        parts.append(f"action on {ds}, split {split}: `{cc[0]['primary']}` against the share observed.\n\n"
                     + md_table(cols, _rows(cc)))
        png = f"early__action__{ds}__{split}.png"
        if (Path(analysis_dir) / png).is_file():
            parts.append(f"![early recognition, action on {ds}](analysis/{png})\n")
    return "\n".join(parts)
