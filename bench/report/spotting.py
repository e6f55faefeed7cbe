"""Gesture spotting (``bench spotting``): a stored action cell's classifier run on-line over continuous
recordings, scored as a robot that must act on a command would be: how often it catches each command, how long
after the command began it decides, and how often it fires when no command was given.

Protocol (the constants below; every one is written into the analysis file):

- **Sets.** Those with command-free time: a null class (``NoCommand``, ``No Activity``) among the labels.
- **Recordings.** The test episodes of each fold grouped by recording (the gesture format's ``meta["video"]`` and
  ``start_frame``) and joined where their frames are contiguous, so a take of ``gestures-stream-sim`` (commands
  between command-free stretches, every frame labelled) is one recording again; a set of separate sequences
  (``service-sim``) gives one recording per sequence.
- **Decisions.** Frames arrive at the set's rate. Every ``STRIDE_MS`` the method classifies the newest ``W``
  frames (fewer at the start of a recording; the first decision once ``MIN_WINDOW_S`` have arrived), where
  ``W`` is the median length of the fold's *training* command instances (what is known before deployment).
  Each fold's model is the cell's, trained again on that fold's training side (:func:`bench.run.runner.rerun_folds`).
- **Triggers.** A command fires when ``CONFIRM`` consecutive decisions give the same command class (not the set's
  null class: ``NoCommand``, ``No Activity``); one trigger per run of equal decisions. It is decided at the
  arrival of the newest frame of its window plus the cell's measured per-step time (``latency.p50_ms``); a
  method whose step is longer than the stride cannot decide at this rate and is left out.
- **Scoring.** A trigger belongs to the command instances its window overlaps: to the one of its own class if
  there is one (a *detection*), else to the most overlapped (a *wrong-class trigger*). A trigger whose window
  overlaps no command is a *false trigger*; the command-free time is the decisions whose window overlaps no
  command, times the stride. Decision latency is the first detection's decision time minus the labelled start
  of the command. False triggers per hour come with an exact Poisson 95 % interval.

Point values per record (no paired test between methods); ``majority`` is the floor (it never fires on a set
whose majority class is the null class).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from math import ceil, exp, lgamma, log
from pathlib import Path
from typing import Sequence

import numpy as np

from bench.core.errors import ConfigError
from bench.core.types import Episode
from bench.datasets.gestures import NO_COMMAND
from bench.datasets.service import NO_ACTIVITY
from bench.report.deadline import json_clean, plot_sets, row_label
from bench.run.runner import rerun_folds
from bench.run.store import Store
from bench.tasks import task_impl
from bench.tasks.streaming import PER_FRAME, SPOTTING_CONFIRM, SPOTTING_STRIDE_MS, frame_subset

__all__ = ["STRIDE_MS", "CONFIRM", "MIN_WINDOW_S", "NULL_CLASSES", "Recording", "recordings", "triggers",
           "score_recording", "poisson_ci", "Spotting", "spotting", "write_outputs", "print_report", "markdown"]

STRIDE_MS = SPOTTING_STRIDE_MS   # one decision every 100 ms (3 frames at 30 fps)
CONFIRM = SPOTTING_CONFIRM       # the same command class at 3 consecutive decisions fires it
MIN_WINDOW_S = 0.5         # no decision before half a second of the recording has arrived
NULL_CLASSES = (NO_COMMAND, NO_ACTIVITY)


@dataclass(frozen=True, slots=True)
class Recording:
    """One continuous recording: the episode (id: the recording's name) and its labelled instances in frame
    order, ``(label, first frame, last frame)``."""

    episode: Episode
    segments: tuple[tuple[str, int, int], ...]


def recordings(episodes: Sequence[Episode]) -> list[Recording]:
    """The recordings the instance episodes came from (module doc): grouped by ``meta["video"]``, ordered by
    ``meta["start_frame"]``, joined where contiguous; an episode without both is a recording of its own."""
    groups: dict[str, list[Episode]] = {}
    alone: list[Recording] = []
    for ep in episodes:
        meta = ep.meta if isinstance(ep.meta, dict) else {}
        if "video" in meta and "start_frame" in meta:
            groups.setdefault(str(meta["video"]), []).append(ep)
        else:
            alone.append(Recording(ep, ((ep.labels.get("action", ""), 0, ep.num_frames - 1),)))
    out = []
    for video, eps in groups.items():
        eps = sorted(eps, key=lambda e: int(e.meta["start_frame"]))
        runs: list[list[Episode]] = [[eps[0]]]
        for ep in eps[1:]:
            prev = runs[-1][-1]
            if int(ep.meta["start_frame"]) == int(prev.meta["start_frame"]) + prev.num_frames:
                runs[-1].append(ep)
            else:
                runs.append([ep])
        for k, run in enumerate(runs):
            first = int(run[0].meta["start_frame"])
            fields = {}
            for name in PER_FRAME:
                parts = [getattr(e, name) for e in run]
                if all(p is not None for p in parts):
                    fields[name] = np.concatenate([np.asarray(p) for p in parts])
            rid = video if len(runs) == 1 else f"{video}@{first}"
            segs = tuple((e.labels.get("action", ""), int(e.meta["start_frame"]) - first,
                          int(e.meta["start_frame"]) - first + e.num_frames - 1) for e in run)
            out.append(Recording(replace(run[0], id=rid, frames=None, labels={}, **fields), segs))
    return sorted(alone + out, key=lambda r: r.episode.id)


def triggers(decisions: Sequence[str], null: str | None, confirm: int = CONFIRM) -> list[tuple[int, str]]:
    """``(decision index, class)`` of every trigger: the ``confirm``-th decision of each run of equal
    decisions of a command class (not ``null``)."""
    out, run = [], 0
    for i, label in enumerate(decisions):
        run = run + 1 if i and label == decisions[i - 1] else 1
        if run == confirm and label != null:
            out.append((i, label))
    return out


@dataclass
class _Tally:
    commands: int = 0
    detected: int = 0
    wrong: int = 0
    false: int = 0
    free_ms: float = 0.0
    total_ms: float = 0.0
    latencies_ms: list[float] = field(default_factory=list)


def score_recording(segments: Sequence[tuple[str, int, int]], ends: Sequence[int], window: int,
                    decisions: Sequence[str], null: str | None, *, fps: float, stride_ms: float,
                    compute_ms: float, confirm: int = CONFIRM, tally: _Tally | None = None) -> _Tally:
    """Add one recording's outcome to ``tally``: decision ``i`` classified frames
    ``max(0, ends[i] - window + 1) .. ends[i]`` (module doc)."""
    t = tally if tally is not None else _Tally()
    cmds = [(k, s) for k, s in enumerate(segments) if s[0] != null]
    t.commands += len(cmds)

    def overlaps(i: int) -> list[tuple[int, int]]:
        a, b = max(0, ends[i] - window + 1), ends[i]
        return [(k, min(b, e) - max(a, s) + 1) for k, (_, s, e) in cmds if s <= b and e >= a]

    for i in range(len(ends)):
        t.total_ms += stride_ms
        if not overlaps(i):
            t.free_ms += stride_ms
    first: dict[int, float] = {}
    for i, label in triggers(decisions, null, confirm):
        ov = overlaps(i)
        if not ov:
            t.false += 1
            continue
        mine = [k for k, _ in ov if segments[k][0] == label]
        if mine:
            k = mine[0]
            first.setdefault(k, (ends[i] - segments[k][1]) / fps * 1000.0 + compute_ms)
        else:
            t.wrong += 1
    t.detected += len(first)
    t.latencies_ms.extend(first[k] for k in sorted(first))
    return t


def poisson_ci(k: int, exposure: float, level: float = 0.95) -> tuple[float, float]:
    """The exact (Garwood) interval of a Poisson rate with ``k`` events in ``exposure`` units."""
    if exposure <= 0:
        return float("nan"), float("nan")
    alpha = 1.0 - level

    def cdf(n: int, mu: float) -> float:      # P(X <= n), X ~ Poisson(mu)
        if mu == 0:
            return 1.0
        return float(sum(exp(j * log(mu) - mu - lgamma(j + 1)) for j in range(n + 1)))

    def solve(target: float, n: int) -> float:   # mu with cdf(n, mu) == target (decreasing in mu)
        lo, hi = 0.0, max(10.0, 4.0 * (n + 10))
        for _ in range(200):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if cdf(n, mid) > target else (lo, mid)
        return (lo + hi) / 2

    lower = 0.0 if k == 0 else solve(1 - alpha / 2, k - 1)
    upper = solve(alpha / 2, k)
    return lower / exposure, upper / exposure


@dataclass(frozen=True, slots=True)
class Spotting:
    """One record's spotting outcome (module doc)."""

    record: str
    method: str                        # the leaderboard's row label
    dataset: str
    split: str
    seed: int
    null_class: str | None
    recordings: int
    hours: float                       # decided time, all recordings
    window_frames: tuple[int, ...]     # W per fold
    compute_ms: float
    commands: int
    detected: int
    detection_rate: float
    latency_ms_median: float | None
    latency_ms_p25: float | None
    latency_ms_p75: float | None
    wrong_triggers: int
    false_triggers: int
    free_hours: float                  # command-free time decided
    false_per_hour: float | None
    false_per_hour_ci: tuple[float, float] | None
    latencies_ms: tuple[float, ...]
    stride_ms: float = STRIDE_MS
    confirm: int = CONFIRM


def _window(train: Sequence[Episode], null: str | None) -> int:
    lengths = [ep.num_frames for ep in train if ep.labels.get("action") != null]
    if not lengths:
        raise ConfigError("no command instance on the training side to size the decision window from")
    return int(np.median(lengths))


def spotting(record_path: Path, store: Store, *, stride_ms: float = STRIDE_MS, confirm: int = CONFIRM,
             data_root: str | Path | None = None) -> Spotting:
    """Spot the commands of every test recording of one stored action record (module doc)."""
    rec = store.get(Path(record_path).stem)
    if rec is None:
        raise ConfigError(f"no record {record_path} in store {store.root}")
    k = rec.key
    if not task_impl(k.task).early:
        raise ConfigError(f"spotting is for sequence labels (the action task), not {k.task}")
    classes = dict(rec.extras or {}).get("labels")
    if not any(c in (classes or ()) for c in NULL_CLASSES):
        raise ConfigError(f"spotting needs command-free time: none of the null classes {', '.join(NULL_CLASSES)} "
                          f"is among {k.dataset}'s test labels")
    if not (stride_ms > 0 and np.isfinite(stride_ms)) or confirm < 1:
        raise ConfigError(f"expected a stride > 0 ms and confirm >= 1, got {stride_ms} and {confirm}")
    compute = float(rec.latency.p50_ms) if rec.latency is not None else 0.0
    if compute > stride_ms:
        raise ConfigError(f"{k.method}'s step takes {compute:.0f} ms (its record's p50), longer than the "
                          f"{stride_ms:g} ms between decisions: it cannot decide at this rate")
    tally, windows, null, n_rec = _Tally(), [], None, 0
    for train, test, model in rerun_folds(rec, data_root=data_root):
        labels = {ep.labels.get("action") for ep in (*train, *test)}
        null = next((c for c in NULL_CLASSES if c in labels), None)
        window = _window(train, null)
        windows.append(window)
        for r in recordings(test):
            ep = r.episode
            stride = max(1, round(stride_ms / 1000.0 * ep.fps))
            start = max(ceil(MIN_WINDOW_S * ep.fps), 1) - 1
            ends = list(range(start, ep.num_frames, stride))
            if not ends:
                continue
            cuts = [frame_subset(ep, np.arange(max(0, f - window + 1), f + 1)) for f in ends]
            decisions = [p.label or "" for p in model.predict(cuts)]
            score_recording(r.segments, ends, window, decisions, null, fps=ep.fps, stride_ms=stride / ep.fps * 1000,
                            compute_ms=compute, confirm=confirm, tally=tally)
            n_rec += 1
    lat = np.asarray(tally.latencies_ms)
    q = (lambda p: float(np.percentile(lat, p))) if lat.size else (lambda p: None)
    free_h = tally.free_ms / 3.6e6
    has_free = null is not None and free_h > 0
    return Spotting(
        Path(record_path).stem, row_label(rec), k.dataset, k.split, k.seed, null, n_rec, tally.total_ms / 3.6e6,
        tuple(windows), compute, tally.commands, tally.detected,
        tally.detected / tally.commands if tally.commands else float("nan"), q(50), q(25), q(75), tally.wrong,
        tally.false, free_h, tally.false / free_h if has_free else None,
        poisson_ci(tally.false, free_h) if has_free else None, tuple(float(x) for x in lat), stride_ms, confirm)


# ---------------------------------------------------------------- outputs


def _plot(results: Sequence[Spotting], path: Path) -> Path | None:
    from bench.report.plots import pyplot, save_png

    rows = sorted(results, key=lambda r: (r.method, r.seed))
    if not rows:
        return None
    fig, (a1, a2) = pyplot().subplots(1, 2, figsize=(8.4, 3.2))
    names = [f"{r.method} (s{r.seed})" for r in rows]
    y = np.arange(len(rows))
    data = [list(r.latencies_ms) or [np.nan] for r in rows]
    a1.boxplot(data, orientation="horizontal", positions=y, widths=0.6, showfliers=False)
    a1.set_yticks(y, [f"{n}: {100 * r.detection_rate:.0f} % caught" for n, r in zip(names, rows)], fontsize=7)
    a1.set_xlabel("decision latency from command onset (ms)")
    a1.grid(alpha=0.3, axis="x")
    rate = [r.false_per_hour if r.false_per_hour is not None else np.nan for r in rows]
    lo = [r.false_per_hour - r.false_per_hour_ci[0] if r.false_per_hour_ci else 0 for r in rows]
    hi = [r.false_per_hour_ci[1] - r.false_per_hour if r.false_per_hour_ci else 0 for r in rows]
    a2.barh(y, rate, xerr=[lo, hi], color="tab:red", alpha=0.7, capsize=2)
    a2.set_yticks(y, [""] * len(rows))
    a2.set_xlabel("false triggers per hour (95 % CI)")
    a2.grid(alpha=0.3, axis="x")
    r0 = rows[0]
    fig.suptitle(f"gesture spotting on {r0.dataset} ({r0.split}): every {r0.stride_ms:g} ms, {r0.confirm} agreeing",
                 fontsize=9)
    return save_png(fig, path)


def write_outputs(results: Sequence[Spotting], out_dir: Path, wall_time_s: float) -> list[Path]:
    """``spotting_action.json`` (protocol, provenance, every result), ``spotting_action.csv`` (a row per record)
    and ``spotting__action__<dataset>__<split>.png``, each written atomically; older plots removed."""
    import csv
    import io
    import json

    from bench.core.files import atomic_write_bytes
    from bench.core.provenance import collect

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"analysis": "gesture spotting (each action method re-run on-line over the test recordings)",
           "protocol": "bench.report.spotting",
           "constants": {"min_window_s": MIN_WINDOW_S, "null_classes": list(NULL_CLASSES)},
           "provenance": collect(wall_time_s), "results": [json_clean(asdict(r)) for r in results]}
    js = out_dir / "spotting_action.json"
    atomic_write_bytes(js, (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())
    cols = ("record", "method", "dataset", "split", "seed", "commands", "detected", "detection_rate",
            "latency_ms_median", "latency_ms_p25", "latency_ms_p75", "wrong_triggers", "false_triggers",
            "free_hours", "false_per_hour", "compute_ms", "stride_ms", "confirm")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in results:
        w.writerow(["" if v is None else (f"{v:.6g}" if isinstance(v, float) else v)
                    for v in (getattr(r, c) for c in cols)])
    cs = out_dir / "spotting_action.csv"
    atomic_write_bytes(cs, buf.getvalue().encode())
    return [js, cs, *plot_sets(results, out_dir, "spotting__action", _plot)]


def _rows(results) -> list[tuple[str, ...]]:
    def ms(v):
        return "–" if v is None else f"{v:.0f}"

    out = []
    for r in sorted(results, key=lambda r: (r["method"], r["seed"])):
        ci = r["false_per_hour_ci"]
        fph = "– (no command-free time)" if r["false_per_hour"] is None else (
            f"{r['false_per_hour']:.0f} [{ci[0]:.0f}, {ci[1]:.0f}]")
        out.append((r["method"], str(r["seed"]), f"{r['detected']} / {r['commands']}",
                    f"{100 * r['detection_rate']:.0f} %", ms(r["latency_ms_median"]),
                    "–" if r["latency_ms_p25"] is None else f"{ms(r['latency_ms_p25'])}–{ms(r['latency_ms_p75'])}",
                    str(r["wrong_triggers"]),
                    f"{r['false_triggers']} in {60 * r['free_hours']:.1f} min", fph))
    return out


_COLS = ("method", "seed", "caught", "detection rate", "latency median (ms)", "latency IQR (ms)",
         "wrong-class triggers", "false triggers", "false / hour [95 % CI]")


def print_report(results: Sequence[Spotting], console) -> None:
    """One table per dataset and split."""
    from rich.table import Table

    groups: dict[tuple[str, str], list[dict]] = {}
    for r in results:
        groups.setdefault((r.dataset, r.split), []).append(asdict(r))
    for (ds, split), rr in sorted(groups.items()):
        t = Table(title=f"gesture spotting on {ds} ({split}): a decision every {rr[0]['stride_ms']:g} ms, "
                        f"{rr[0]['confirm']} agreeing fire a command")
        for col in _COLS:
            t.add_column(col, justify="left" if col == "method" else "right")
        for row in _rows(rr):
            t.add_row(*row)
        console.print(t)


def markdown(task: str, analysis_dir: Path) -> str:
    """The leaderboard's spotting section of the action task from ``spotting_action.json`` (empty without it)."""
    import json

    from bench.report.text import md_table

    path = Path(analysis_dir) / "spotting_action.json"
    if task != "action" or not path.is_file():
        return ""
    doc = json.loads(path.read_text())
    results = doc.get("results", [])
    if not results:
        return ""
    prov = doc.get("provenance", {})
    r0 = results[0]
    parts = ["#### Gesture spotting: commands caught on-line, decision latency, false triggers\n\n"
             f"Each method, rebuilt as its cell made it, classifies the newest frames of every test recording "
             f"every {r0['stride_ms']:g} ms; {r0['confirm']} agreeing decisions of a command class fire it "
             "(`bench spotting`, analysis/spotting_action.json: code "
             f"{str(prov.get('git_sha', '?'))[:7]}, {prov.get('cpu', '?')}, {prov.get('date', '?')}). Latency "
             "is from the labelled start of the command to the decision, the method's measured step included; "
             "a false trigger fires where the window holds no command. Point values, no paired test.\n"]
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in results:
        groups.setdefault((r["dataset"], r["split"]), []).append(r)
    for (ds, split), rr in sorted(groups.items()):
        parts.append(f"action on {ds}, split {split} ({rr[0]['recordings']} recordings, "
                     f"{60 * rr[0]['hours']:.1f} min; null class {rr[0]['null_class'] or 'none'}).\n\n"
                     + md_table(_COLS, _rows(rr)))
        png = f"spotting__action__{ds}__{split}.png"
        if (Path(analysis_dir) / png).is_file():
            parts.append(f"![gesture spotting, action on {ds}](analysis/{png})\n")
    return "\n".join(parts)
