"""Deadline curves (``bench deadline``): a stored cell's score when its outputs arrive late, from its predictions.

The streaming protocol is :mod:`bench.tasks.streaming` (Li, Wang and Ramanan, ECCV 2020): at every ground-truth
frame the score uses the newest output the method had finished by then, given a per-step compute time. For a
per-frame task (keypoints2d) the streaming predictions follow from the stored ones, so a whole curve (the score
against the compute time) is drawn from a record without running the method; the curve carries over between
machines, and the cell's own measured per-step time (``latency.p50_ms`` of its record, from the machine that ran
it) is marked on it. The floor (:data:`bench.report.ranking.FLOORS`, e.g. ``mean-pose``) is scored the same way at
its own measured time; ``below_floor_ms`` is the first latency of the grid at which the method scores below it.

A stateful task (tracking) cannot answer from stored predictions: the method is rebuilt as its cell made it
(:func:`bench.run.runner.rerunner`: the zoo checkpoint loaded, else trained again) and re-run at each latency on
the frames it would have started on; the curve is then this machine's, like any run.

Like the sensor sweep it is an analysis, not a leaderboard: per task ``deadline.json`` (keypoints2d) or
``deadline_<task>.json`` (every curve with its provenance), the same as CSV, and one plot per dataset and split,
written under ``leaderboards/analysis/``; the store is not changed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from bench.core.errors import ConfigError
from bench.core.types import RunRecord
from bench.report.ranking import FLOORS
from bench.run.store import Store
from bench.run.runner import streamer
from bench.run.streaming import measured_ms
from bench.tasks import task_impl
from bench.tasks.streaming import DEFAULT_LATENCIES_MS, LatencyModel, TooLate

__all__ = ["DeadlineCurve", "deadline_curve", "streaming_values", "row_label", "floor_record", "curve_axes",
           "json_clean", "plot_sets", "doc_name",
           "write_outputs", "print_report", "markdown"]


@dataclass(frozen=True, slots=True)
class DeadlineCurve:
    """One record's streaming scores over a latency grid (``values[metric][k]`` at ``latencies_ms[k]``)."""

    record: str
    method: str                       # the leaderboard's row label: method[+preset][<pretrain]
    task: str
    dataset: str
    split: str
    seed: int
    primary: str
    offline: float                    # the record's own primary value (latency 0, with its CI in the record)
    latencies_ms: tuple[float, ...]
    values: dict[str, tuple[float, ...]]
    staleness_ms: tuple[float, ...]   # mean age of the output used, over frames that have one
    model: str                        # the latency model of the marked point
    model_ms: float | None            # its per-step time (None: the record has no measured time)
    at_model: dict[str, float]        # the streaming values at model_ms
    floor: str | None = None          # the floor's row label, where the store has its record
    floor_value: float | None = None  # the floor's primary value streamed at its own measured time
    below_floor_ms: float | None = None   # first grid latency where the primary is below the floor's


def _ms(v: float) -> str:
    return f"{v:.3g}" if v < 10 else f"{v:.1f}"


def row_label(rec: RunRecord) -> str:
    """The leaderboard's row label of a record: method[+preset][<pretrain]."""
    k = rec.key
    out = k.method + (f"+{k.preset}" if k.preset else "")
    return out + (f"<{k.pretrain.dataset}" if k.pretrain else "")


def streaming_values(record: RunRecord, store: Store, latencies_ms: Sequence[float], *,
                     data_root: str | Path | None = None) -> tuple[list[dict[str, float]], list[float]]:
    """The task's values (no CIs) of ``record``'s outputs streamed at each latency, and the mean staleness of the
    outputs used; the episodes the task streams (not robustness copies). A per-frame task streams the
    stored predictions; a stateful one re-runs the method (trained again, or its zoo checkpoint) on the frames it
    would have started on at each latency (:func:`bench.run.runner.streamer`)."""
    stream = streamer(record, store, data_root=data_root)
    values, stale = [], []
    for lat in latencies_ms:
        try:
            preds, age = stream.at(lat)
        except TooLate as exc:                          # no point on the curve at this compute time
            values.append({})
            age = exc.staleness_ms
        else:
            values.append(stream.task.values(stream.episodes, preds))
        stale.append(age)
    return values, stale


def floor_record(record: RunRecord, store: Store) -> RunRecord | None:
    """The task's floor (``FLOORS``) on the record's set, lowest seed, where the store has it."""
    k = record.key
    floor = FLOORS.get(k.task)
    if floor is None or k.method == floor:
        return None
    found = [r for _, r in store.records()
             if r.key.method == floor and (r.key.task, r.key.dataset, r.key.split) == (k.task, k.dataset, k.split)
             and r.key.limit == k.limit]
    return min(found, key=lambda r: (r.key.seed, row_label(r))) if found else None


def deadline_curve(record_path: Path, store: Store, latencies_ms: Sequence[float] = DEFAULT_LATENCIES_MS, *,
                   model: LatencyModel = LatencyModel("measured"),
                   data_root: str | Path | None = None) -> DeadlineCurve:
    """The deadline curve of one stored record (module doc)."""
    rec = store.get(Path(record_path).stem)
    if rec is None:
        raise ConfigError(f"no record {record_path} in store {store.root}")
    lats = tuple(float(x) for x in latencies_ms)
    if not lats or any(not np.isfinite(x) or x < 0 for x in lats) or list(lats) != sorted(set(lats)):
        raise ConfigError(f"latencies: expected increasing distinct numbers >= 0 (ms), got {list(latencies_ms)}")
    k = rec.key
    primary = task_impl(k.task).spec.primary
    measured = measured_ms(rec)
    model_ms = None if model.kind != "fixed" and measured is None else model.resolve(measured)
    grid = lats + ((model_ms,) if model_ms is not None else ())
    vals, stale = streaming_values(rec, store, grid, data_root=data_root)
    names = sorted({n for v in vals[:len(lats)] for n in v})
    values = {n: tuple(float(v.get(n, np.nan)) for v in vals[:len(lats)]) for n in names}
    at_model = vals[-1] if model_ms is not None else {}
    offline = next((m.value for m in rec.metrics if m.name == primary), float("nan"))
    floor_rec = floor_record(rec, store)
    floor_value = below = None
    if floor_rec is not None:
        f_ms = measured_ms(floor_rec) or 0.0
        floor_value = streaming_values(floor_rec, store, (f_ms,), data_root=data_root)[0][0].get(primary)
        if floor_value is not None:
            higher = next(m.direction for m in task_impl(k.task).spec.metrics if m.name == primary) == "higher"
            worse = [x for x, v in zip(lats, values.get(primary, ())) if (v < floor_value if higher
                                                                           else v > floor_value)]
            below = worse[0] if worse else None
    return DeadlineCurve(Path(record_path).stem, row_label(rec), k.task, k.dataset, k.split, k.seed, primary,
                         float(offline), lats, values, tuple(stale[:len(lats)]), model.label, model_ms,
                         {n: float(v) for n, v in at_model.items()},
                         row_label(floor_rec) if floor_rec is not None else None, floor_value, below)


def curve_axes(curves) -> tuple[object, object, dict]:
    """A figure and axes for one set's curves, and a style per ``"<method> (seed N)"`` label."""
    from bench.report.plots import pyplot, series_styles

    fig, ax = pyplot().subplots(figsize=(5.4, 3.4))
    return fig, ax, series_styles(sorted({f"{c.method} (seed {c.seed})" for c in curves}))


def json_clean(x):
    """``x`` with non-finite floats as None (JSON has no NaN), through dicts, lists and tuples."""
    if isinstance(x, float):
        return x if np.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_clean(v) for v in x]
    return x


def _plot(curves: Sequence[DeadlineCurve], path: Path) -> Path | None:
    from bench.report.plots import save_png, legend_outside

    if not curves:
        return None
    fig, ax, styles = curve_axes(curves)
    primary = curves[0].primary
    for c in sorted(curves, key=lambda c: (c.method, c.seed)):
        lab = f"{c.method} (seed {c.seed})"
        st = styles[lab]
        ax.plot(c.latencies_ms, c.values.get(primary, ()), color=st["color"], marker=st["marker"], ms=3, lw=1,
                label=lab)
        if c.model_ms is not None and primary in c.at_model:
            ax.plot([c.model_ms], [c.at_model[primary]], color=st["color"], marker="*", ms=11, mec="black", mew=0.5,
                    ls="none")
    floors = {(c.floor, c.floor_value) for c in curves if c.floor_value is not None}
    for name, v in sorted(floors):
        ax.axhline(v, color="grey", ls="--", lw=1, label=f"floor: {name} (streamed)")
    lats = curves[0].latencies_ms
    ax.set_xscale("symlog", linthresh=max(min((x for x in lats if x > 0), default=33.0), 1.0), linscale=0.5)
    ax.set_xlim(-0.5, max(lats) * 1.05 if max(lats) > 0 else 1.0)
    ticks: list[float] = []
    for x in lats:                                   # grid values about a factor of 2 apart
        if len(ticks) < 2 or x >= 1.9 * ticks[-1]:
            ticks.append(x)
    ax.set_xticks(ticks, [f"{x:g}" for x in ticks])
    ax.minorticks_off()
    ax.set_xlabel(f"per-step compute time (ms; star: latency model {curves[0].model})")
    ax.set_ylabel(f"streaming {primary}")
    c0 = curves[0]
    ax.set_title(f"{c0.task} on {c0.dataset} ({c0.split}): score at the deadline")
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax)
    return save_png(fig, path)


def doc_name(task: str) -> str:
    """The analysis file stem of ``task``'s curves: ``deadline`` for keypoints2d, ``deadline_<task>`` else."""
    return "deadline" if task == "keypoints2d" else f"deadline_{task}"


def write_outputs(curves: Sequence[DeadlineCurve], out_dir: Path, wall_time_s: float) -> list[Path]:
    """Per task: ``<doc>.json`` (provenance and every curve), ``<doc>.csv`` (one row per record and latency) and
    ``deadline__<task>__<dataset>__<split>.png``, each written atomically (:func:`doc_name`); older plots of
    that task's other sets removed, other tasks' files left as they are."""
    import csv
    import io
    import json

    from bench.core.files import atomic_write_bytes
    from bench.core.provenance import collect

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for task in sorted({c.task for c in curves}):
        these = [c for c in curves if c.task == task]
        how = ("re-run on the frames each method would have started on" if task_impl(task).streaming == "rerun"
               else "from stored predictions")
        doc = {"analysis": f"deadline curves (streaming evaluation {how})",
               "protocol": "bench.tasks.streaming", "provenance": collect(wall_time_s),
               "curves": [json_clean(asdict(c)) for c in these]}
        js = out_dir / f"{doc_name(task)}.json"
        atomic_write_bytes(js, (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["record", "method", "task", "dataset", "split", "seed", "latency_ms", "metric", "value",
                    "staleness_ms"])
        for c in these:
            for i, lat in enumerate(c.latencies_ms):
                for name in sorted(c.values):
                    w.writerow([c.record, c.method, c.task, c.dataset, c.split, c.seed, f"{lat:g}", name,
                                f"{c.values[name][i]:.6f}", f"{c.staleness_ms[i]:.3f}"])
        cs = out_dir / f"{doc_name(task)}.csv"
        atomic_write_bytes(cs, buf.getvalue().encode())
        paths += [js, cs, *plot_sets(these, out_dir, f"deadline__{task}", _plot)]
    return paths


def plot_sets(curves, out_dir: Path, prefix: str, plot) -> list[Path]:
    """``plot(curves of one dataset and split, path)`` to ``<prefix>__<dataset>__<split>.png`` for each set;
    older ``<prefix>__*.png`` plots of sets no longer drawn are removed. The plots written."""
    groups: dict[tuple[str, str], list] = {}
    for c in curves:
        groups.setdefault((c.dataset, c.split), []).append(c)
    written = []
    for (ds, split), cc in sorted(groups.items()):
        png = plot(cc, out_dir / f"{prefix}__{ds}__{split}.png")
        if png is not None:
            written.append(png)
    for old in out_dir.glob(f"{prefix}__*.png"):
        if old not in written:
            old.unlink()
    return written


def print_report(curves: Sequence[DeadlineCurve], console) -> None:
    """One table per task, dataset and split: the primary metric offline, at the measured time, over the grid."""
    from rich.table import Table

    groups: dict[tuple[str, str, str], list[DeadlineCurve]] = {}
    for c in curves:
        groups.setdefault((c.task, c.dataset, c.split), []).append(c)
    for (task, ds, split), cc in sorted(groups.items()):
        lats = cc[0].latencies_ms
        model = cc[0].model
        t = Table(title=f"{task} on {ds} ({split}): streaming {cc[0].primary} against per-step compute time "
                        f"(marked point: latency model {model})")
        for col in ("method", "seed", f"{model} ms", f"at {model}", *(f"{x:g} ms" for x in lats),
                    "below floor from"):
            t.add_column(col, justify="left" if col == "method" else "right")
        for c in sorted(cc, key=lambda c: (c.method, c.seed)):
            at = c.at_model.get(c.primary)
            t.add_row(c.method, str(c.seed), "-" if c.model_ms is None else _ms(c.model_ms),
                      "-" if at is None else f"{at:.4f}",
                      *(f"{v:.4f}" if np.isfinite(v) else "-" for v in c.values.get(c.primary, ())),
                      "-" if c.below_floor_ms is None else f"{c.below_floor_ms:g} ms")
        console.print(t)


def markdown(task: str, analysis_dir: Path) -> str:
    """The leaderboard's streaming section of ``task`` from ``analysis_dir/deadline.json`` (empty without it):
    per dataset and split, the primary metric offline, at each cell's measured step time and over the grid, the
    latency from which it is below the floor, and the plot."""
    import json

    from bench.report.text import md_table

    path = Path(analysis_dir) / f"{doc_name(task)}.json"
    if not path.is_file():
        return ""
    doc = json.loads(path.read_text())
    curves = [c for c in doc.get("curves", []) if c.get("task") == task]
    if not curves:
        return ""
    prov = doc.get("provenance", {})
    parts = [f"#### Streaming: {task} scores at the deadline\n\n"
             "At every ground-truth frame the score uses the newest output the method had finished by then, "
             "given a per-step compute time (streaming perception: Li, Wang and Ramanan, ECCV 2020; "
             "`bench.tasks.streaming`); latency 0 is the offline score. "
             + ("Each method re-run on exactly the frames it would have started on (a tracker's output depends on "
                "the frames it saw), by " if task_impl(task).streaming == "rerun"
                else "Drawn from the stored predictions by ")
             + f"`bench deadline` (analysis/{doc_name(task)}.json: code {str(prov.get('git_sha', '?'))[:7]}, "
             f"{prov.get('cpu', '?')}, {prov.get('date', '?')}). The marked time is each cell's measured median "
             "step (batch 1, one thread, on the machine that ran it); the floor is streamed at its own.\n"]
    groups: dict[tuple[str, str], list[dict]] = {}
    for c in curves:
        groups.setdefault((c["dataset"], c["split"]), []).append(c)
    for (ds, split), cc in sorted(groups.items()):
        primary = cc[0]["primary"]
        lats = cc[0]["latencies_ms"]
        cols = ("method", "seed", f"step (ms, {cc[0]['model']})", f"{primary} at that step",
                *(f"{x:g} ms" for x in lats), "below the floor from")

        def num(v):
            return "–" if v is None else f"{v:.4f}"

        rows = [(c["method"], str(c["seed"]), "–" if c["model_ms"] is None else _ms(c["model_ms"]),
                 num(c["at_model"].get(primary)), *(num(v) for v in c["values"].get(primary, [])),
                 "–" if c["below_floor_ms"] is None else f"{c['below_floor_ms']:g} ms")
                for c in sorted(cc, key=lambda c: (c["method"], c["seed"]))]
        floor = next((c for c in cc if c.get("floor_value") is not None), None)
        note = (f"Floor: {floor['floor']} streamed at its own step time, {primary} {floor['floor_value']:.4f}; "
                "\"below the floor from\" compares point estimates on the same frames (no paired test)."
                if floor else "No floor record in the store for this set.")
        png = f"analysis/deadline__{task}__{ds}__{split}.png"
        parts.append(f"{task} on {ds}, split {split}: streaming `{primary}` against the per-step compute time.\n\n"
                     + md_table(cols, rows) + f"\n{note}\n")
        if (Path(analysis_dir) / Path(png).name).is_file():
            parts.append(f"![deadline curves, {task} on {ds}]({png})\n")
    return "\n".join(parts)
