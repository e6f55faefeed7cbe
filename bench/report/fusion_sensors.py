"""How good must the delayed full-body stream be for a filter to beat holding it? (``bench sweep-sensors``)

The fusion task's phone model (:class:`bench.sensors.streams.SmartphoneFullBody`: white noise plus an
AR(1) drift) is fixed by the protocol. This analysis keeps everything else of the protocol and re-simulates the
delayed stream (and the headset's, as the protocol does; a dataset's own recorded streams are set aside) over a grid of (white noise, drift) levels, runs training-free fusion methods on each, and reports
per level the MPJPE of each method and where each method stops beating the reference (hold-last).

It is an analysis, not a leaderboard: its numbers are computed here, written with their provenance to
``fusion_sensors.json`` beside a CSV and a plot, and never enter the results store (they are not cells of the
protocol). The stored leaderboard cells use the protocol's default phone model only.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from bench.methods.base import Method
from bench.core.errors import ConfigError
from bench.core.progress import progress_bar
from bench.core.types import Episode

MAX_SENSOR_ERROR_M = 1.0   # a larger noise or drift is a unit mistake (centimetres given as metres)

__all__ = ["SweepResult", "sweep_sensors", "crossovers", "write_outputs", "print_report", "DEFAULT_NOISE", "DEFAULT_DRIFT"]

DEFAULT_NOISE = (0.0025, 0.005, 0.01, 0.015, 0.02, 0.03, 0.05)   # metres per axis, white
DEFAULT_DRIFT = (0.0, 0.01, 0.02)                                 # metres per axis, AR(1) drift
_METRICS = ("mpjpe", "mpjpe_abs", "mpjpe_unseen")


@dataclass(frozen=True, slots=True)
class SweepResult:
    """Tidy rows ``(method, noise_std, drift_std, seed, metric, value)`` plus what produced them."""

    rows: list[dict]
    dataset: str
    dataset_revision: str
    methods: tuple[str, ...]
    reference: str
    noise: tuple[float, ...]
    drift: tuple[float, ...]
    seeds: tuple[int, ...]
    drift_tau: float
    protocol_hash: str
    recorded_streams_set_aside: int = 0     # episodes whose recorded streams were replaced by simulated ones

    def frame(self):
        import pandas as pd

        return pd.DataFrame(self.rows, columns=["method", "noise_std", "drift_std", "seed", "metric", "value"])

    def means(self):
        """Mean over seeds: one row per (method, noise_std, drift_std, metric)."""
        df = self.frame()
        return (df.groupby(["method", "noise_std", "drift_std", "metric"], sort=True)["value"]
                .agg(["mean", "std", "count"]).reset_index())


def _training_free(method_cls: type[Method]) -> bool:
    return method_cls.fit is Method.fit and method_cls.pretrain is Method.pretrain


def sweep_sensors(episodes: Sequence[Episode], method_classes: Sequence[type[Method]], *, dataset: str,
                  dataset_revision: str, noise: Sequence[float] = DEFAULT_NOISE,
                  drift: Sequence[float] = DEFAULT_DRIFT, seeds: Sequence[int] = (0, 1, 2),
                  reference: str = "hold-last", progress: bool = False) -> SweepResult:
    """Run every method on every (noise, drift, seed) with the fusion protocol's other settings unchanged."""
    from bench.tasks.fusion import FusionTask

    if not method_classes:
        raise ConfigError("sweep-sensors needs at least one method")
    names = [m.name for m in method_classes]
    if reference not in names:
        raise ConfigError(f"the reference method {reference!r} must be one of the swept methods ({', '.join(names)})")
    for m in method_classes:
        if "fusion" not in m.tasks:
            raise ConfigError(f"method {m.name!r} does not do the fusion task (its tasks: {', '.join(m.tasks)})")
        if not _training_free(m):
            raise ConfigError(f"method {m.name!r} learns from training data; the sensor sweep runs training-free "
                              f"methods only (it would otherwise train once per noise level)")
    for label, values in (("noise", noise), ("drift", drift)):
        if not values or any(not np.isfinite(v) or v < 0 for v in values):
            raise ConfigError(f"--{label} needs one or more non-negative numbers (metres per axis), got {values}")
        if any(v > MAX_SENSOR_ERROR_M for v in values):
            raise ConfigError(f"--{label} is in metres per axis: {max(values):g} m is not a body tracker's error "
                              f"(at most {MAX_SENSOR_ERROR_M:g} m); give e.g. 0.02 for 2 cm")
    if not seeds:
        raise ConfigError("sweep-sensors needs at least one seed")
    # a dataset's own recorded streams (the D-LSAM release's IOBT and TDPT) would be used as they are by the task,
    # whatever the sweep asks for: set them aside so both streams are simulated from the ground truth
    replaced = sum(1 for ep in episodes if ep.streams)
    episodes = [replace(ep, streams=()) if ep.streams else ep for ep in episodes]
    base = FusionTask()
    grid = [(n, d, s) for d in drift for n in noise for s in seeds]
    rows: list[dict] = []
    with progress_bar(progress) as b:
        task_id = b.add_task("sensor sweep", total=len(grid) * len(method_classes)) if b else None
        for n, d, s in grid:
            task = FusionTask(replace(base.protocol, full=replace(base.protocol.full, noise_std=n, drift_std=d)))
            eps = task.prepare(episodes, seed=s)
            for m in method_classes:
                preds = m(seed=s).predict(eps)
                for v in task.score(eps, preds, seed=s):
                    metric = v.name.split("@")[0]
                    if metric in _METRICS and "[" not in v.name:
                        rows.append({"method": m.name, "noise_std": float(n), "drift_std": float(d), "seed": int(s),
                                     "metric": v.name, "value": float(v.value)})
                if b:
                    b.advance(task_id)
    return SweepResult(rows, dataset, dataset_revision, tuple(names), reference, tuple(map(float, noise)),
                       tuple(map(float, drift)), tuple(map(int, seeds)), base.protocol.full.drift_tau,
                       base.protocol_hash(), replaced)


def crossovers(result: SweepResult, metric: str = "mpjpe@100ms") -> list[dict]:
    """Per (method other than the reference, drift): the white-noise level at which the method stops beating
    the reference, linearly interpolated between grid points on the seed means. ``None`` where it never beats
    it on the grid (``beats_at_lowest`` False) or beats it everywhere (``beats_at_highest`` True)."""
    means = result.means()
    means = means[means["metric"] == metric]
    out = []
    for method in result.methods:
        if method == result.reference:
            continue
        for d in result.drift:
            def curve(name):
                sub = means[(means["method"] == name) & (means["drift_std"] == d)].sort_values("noise_std")
                return sub["noise_std"].to_numpy(), sub["mean"].to_numpy()

            xs, ours = curve(method)
            _, ref = curve(result.reference)
            gap = ours - ref                                  # < 0: the method beats the reference
            at = None
            for i in range(len(xs) - 1):
                if gap[i] < 0 <= gap[i + 1]:
                    at = float(xs[i] + (xs[i + 1] - xs[i]) * (-gap[i]) / (gap[i + 1] - gap[i]))
                    break
            out.append({"method": method, "reference": result.reference, "metric": metric, "drift_std": d,
                        "crossover_noise_std": at, "beats_at_lowest": bool(gap[0] < 0),
                        "beats_at_highest": bool(gap[-1] < 0)})
    return out


def write_outputs(result: SweepResult, out_dir: Path, wall_time_s: float) -> list[Path]:
    """``fusion_sensors.csv`` (seed means), ``fusion_sensors.json`` (provenance, grid, crossovers, every row)
    and ``fusion_sensors.png``, each written atomically."""
    import json

    from bench.core.provenance import collect
    from bench.core.files import atomic_write_bytes

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv = out_dir / "fusion_sensors.csv"
    atomic_write_bytes(csv, result.means().to_csv(index=False, float_format="%.6f").encode())
    doc = {
        "analysis": "fusion sensor sweep", "dataset": result.dataset, "dataset_revision": result.dataset_revision,
        "synthetic_streams": True, "fusion_protocol_hash": result.protocol_hash, "methods": list(result.methods),
        "reference": result.reference, "noise_std": list(result.noise), "drift_std": list(result.drift),
        "drift_tau_s": result.drift_tau, "seeds": list(result.seeds),
        "recorded_streams_set_aside": result.recorded_streams_set_aside,
        "crossovers": {m: crossovers(result, m) for m in ("mpjpe@100ms", "mpjpe@400ms")},
        "provenance": collect(wall_time_s), "rows": result.rows,
    }
    js = out_dir / "fusion_sensors.json"
    atomic_write_bytes(js, (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())
    paths = [csv, js]
    png = plot(result, out_dir / "fusion_sensors.png")
    if png is not None:
        paths.append(png)
    return paths


def plot(result: SweepResult, path: Path) -> Path | None:
    """MPJPE against the phone's white noise, one panel per delay, one line per (method, drift)."""
    from bench.report.plots import pyplot, save_png, legend_outside, series_styles

    means = result.means()
    delays = sorted({m.split("@")[1] for m in means["metric"] if m.startswith("mpjpe@")}, key=lambda t: int(t[:-2]))
    if not delays:
        return None
    from bench.sensors.streams import SmartphoneFullBody

    default = SmartphoneFullBody()
    plt = pyplot()
    fig, axes = plt.subplots(1, len(delays), figsize=(4.6 * len(delays), 3.4), squeeze=False)
    styles = ["-", "--", ":", "-."]                 # line style: drift; colour and marker: method
    colours = series_styles(result.methods)
    for ax, tag in zip(axes[0], delays):
        sub = means[means["metric"] == f"mpjpe@{tag}"]
        for method in result.methods:
            for di, d in enumerate(result.drift):
                line = sub[(sub["method"] == method) & (sub["drift_std"] == d)].sort_values("noise_std")
                ax.plot(line["noise_std"] * 100, line["mean"] * 100, styles[di % len(styles)], ms=3,
                        label=f"{method}, drift {d * 100:g} cm", **colours[method])
        ax.axvline(default.noise_std * 100, color="0.5", lw=0.8, ls=":")
        ax.annotate(f"protocol: {default.noise_std * 100:g} cm + {default.drift_std * 100:g} cm drift",
                    (default.noise_std * 100, 0.02), xycoords=("data", "axes fraction"), fontsize=7, color="0.4",
                    rotation=90, ha="right", va="bottom")
        ax.set_title(f"full-body stream {tag} late ({result.dataset})")
        ax.set_xlabel("phone white noise (cm per axis)")
        ax.set_ylabel("MPJPE, root-relative (cm)")
        ax.grid(alpha=0.3)
    legend_outside(axes[0][-1])          # one legend for every panel, beside the last, over no data
    fig.suptitle(f"seed means over {len(result.seeds)} seeds; drift is AR(1), tau {result.drift_tau:g} s", fontsize=8)
    return save_png(fig, path)


def print_report(result: SweepResult, console) -> None:
    """Per delay, a rich table of seed-mean MPJPE (cm; the best method of each row in bold) and the crossovers."""
    from rich.table import Table

    means = result.means()
    for metric in ("mpjpe@100ms", "mpjpe@400ms"):
        sub = means[means["metric"] == metric]
        table = Table("drift (cm)", "noise (cm)", *result.methods,
                      title=f"{metric}, root-relative (cm), {result.dataset}, mean of {len(result.seeds)} seeds")
        for (d, n), grp in sub.groupby(["drift_std", "noise_std"], sort=True):
            vals = dict(zip(grp["method"], grp["mean"]))
            best = min(vals, key=vals.get)
            table.add_row(f"{d * 100:g}", f"{n * 100:g}",
                          *[(f"[bold]{vals[m] * 100:.2f}[/bold]" if m == best else f"{vals[m] * 100:.2f}")
                            for m in result.methods])
        console.print(table)
        for c in crossovers(result, metric):
            if c["crossover_noise_std"] is not None:
                where = f"up to {c['crossover_noise_std'] * 100:.2f} cm white noise"
            else:
                where = "at every noise level swept" if c["beats_at_highest"] else "at no noise level swept"
            console.print(f"  {metric}, drift {c['drift_std'] * 100:g} cm: {c['method']} beats {c['reference']} "
                          f"{where}")
