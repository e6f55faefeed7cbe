"""The `bench` command: a thin front over the Python API.

    bench ls datasets|baselines|metrics|tasks
    bench run METHOD DATASET [--task T] [--split S] [--seed N] [--limit K] [--preset full] [--pretrain-on D[:S]] [--store DIR] [--force]
    bench suite NAME [--store DIR] [--force]
    bench grid (--suite NAME | --methods A,B --datasets X,Y [--seeds 0,1]) [--executor local|ray] [--workers N]
               [--address ADDR] [--keep-going] [--store DIR] [--force]
    bench rescore [RECORD ...] [--store DIR]
    bench compare A B [--check]        (two records or two stores)
    bench latency-check BENCH.json [--ratio 3] [--update]
    bench export mcap --run RECORD [--out FILE]
    bench export lerobot (DATASET | --run RECORD) --out DIR
    bench leaderboard [--store DIR] [--out DIR] [--print]
    bench regress [--store DIR] [--baseline FILE] [--update]
    bench data info NAME [--root DIR]
    bench data synth NAME --out DIR [--subjects N --reps N --seed N]
    bench data verify [NAME ...] [--root DIR] [--update]
    bench score coco-keypoints GT.json RESULTS.json [--json]
    bench sweep-sensors [--dataset aistpp] [--methods hold-last,ekf,ekf-ca] [--noise ...] [--drift ...] [--out DIR]

User errors print one line (``error: ...``) and exit 2. Heavy modules are imported inside the commands, so
``bench ls`` stays fast and imports no torch.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bench.errors import BenchError, ConfigError

__all__ = ["main"]


def _console():
    from rich.console import Console

    return Console(highlight=False)


def escape(text: str) -> str:
    """Text shown in a rich table verbatim ("[ekf]" is not markup)."""
    from rich.markup import escape as _escape

    return _escape(text)


def _cmd_ls(args) -> int:
    from rich.table import Table

    if args.what == "tasks":
        from bench.tasks import TASKS

        table = Table("task", "primary", "metrics", "default split", "status")
        for t in TASKS.values():
            table.add_row(t.name, t.primary, ", ".join(m.name for m in t.metrics), t.default_split,
                          "runnable" if t.runnable else "declared (not runnable yet)")
    else:
        from bench import registries

        reg = {"datasets": registries.datasets, "baselines": registries.baselines,
               "metrics": registries.metrics}[args.what]
        table = Table("name", "description")
        for e in reg.entries():
            table.add_row(e.name, e.description)
    _console().print(table)
    return 0


def _metrics_table(record, title: str):
    from rich.table import Table

    table = Table(title=title)
    for col in ("metric", "value", "95% CI", "n", "unit"):
        table.add_column(col, no_wrap=True)
    protocols: list[str] = []
    for m in record.metrics:
        if m.protocol not in protocols:
            protocols.append(m.protocol)
        ci = f"[{m.ci_low:.4f}, {m.ci_high:.4f}]" if m.ci_low is not None else "–"
        mark = "*" * (protocols.index(m.protocol) + 1)
        table.add_row(m.name + mark, f"{m.value:.4f}", ci, str(m.n), m.unit)
    if record.latency is not None:
        lat = record.latency
        table.add_row("latency p50 / p95", f"{lat.p50_ms:.3f} / {lat.p95_ms:.3f}", "–",
                      str(lat.iterations), "ms")
    notes = ["*" * (i + 1) + " " + p for i, p in enumerate(protocols)]
    units = sorted({m.unit_of_analysis for m in record.metrics if m.unit_of_analysis})
    if units:
        notes.append(f"n: number of bootstrap units ({', '.join(units)})")
    if record.latency is not None:
        notes.append(f"latency: {record.latency.what}, {record.latency.warmup} warm-up calls, "
                     f"{record.latency.threads} thread(s)")
    table.caption = "\n".join(notes)
    table.caption_justify = "left"
    return table


def _rel(path: Path) -> str:
    import os

    rel = os.path.relpath(path)
    return rel if not rel.startswith("..") else str(path)


def _run_one(cell, args, console) -> int:
    from bench.runner import run_cell

    result = run_cell(cell.method, cell.dataset, task=cell.task, split=cell.split, seed=cell.seed,
                      limit=cell.limit, store=args.store, force=args.force, data_root=getattr(args, "data_root", None),
                      progress=console.is_terminal, preset=cell.preset, pretrain=cell.pretrain)
    k = result.record.key
    title = f"{k['method']} on {k['dataset']} ({k['task']}, split {k['split']}, seed {k['seed']})"
    if k.get("pretrain"):
        title += f", pre-trained on {k['pretrain']['dataset']}"
    if result.skipped:
        console.print(f"[dim]skipped {title}: the store already holds this cell ({result.path}); "
                      f"--force runs it again[/dim]")
    console.print(_metrics_table(result.record, title))
    if not result.skipped:
        console.print(f"record: {_rel(result.path)}")
    return 0


def _cmd_run(args) -> int:
    from bench.runner import Cell

    cell = Cell(method=args.method, dataset=args.dataset, task=args.task, split=args.split, seed=args.seed,
                limit=args.limit, preset=args.preset, pretrain=args.pretrain_on)
    return _run_one(cell, args, _console())


def _cmd_suite(args) -> int:
    from bench.suites import get_suite

    console = _console()
    cells = get_suite(args.name)
    for i, cell in enumerate(cells, start=1):
        console.rule(f"[{i}/{len(cells)}] {cell.method} · {cell.dataset}")
        _run_one(cell, args, console)
    return 0


def _cmd_grid(args) -> int:
    from rich.table import Table

    from bench.grid import expand, run_grid

    if args.suite:
        from bench.suites import get_suite

        cells = list(get_suite(args.suite))
    else:
        if not args.methods or not args.datasets:
            raise ConfigError("bench grid needs --suite NAME, or --methods and --datasets")
        cells = expand(args.methods.split(","), args.datasets.split(","),
                       seeds=_seed_list(args.seeds), task=args.task, split=args.split,
                       limit=args.limit)
    console = _console()
    counts = {"ran": 0, "skipped": 0, "failed": 0}
    progress = _cell_progress(console, len(cells))
    with progress:
        bar = progress.add_task("cells", total=len(cells))

        def on_outcome(o) -> None:
            counts[o.status] += 1
            progress.advance(bar)

        outcomes = run_grid(cells, store=args.store, executor=args.executor, workers=args.workers,
                            address=args.address, force=args.force, keep_going=args.keep_going,
                            data_root=args.data_root, on_outcome=on_outcome)
    table = Table("method", "dataset", "task", "seed", "status", "record / error", title="grid")
    for o in outcomes:
        c = o.cell
        table.add_row(escape(c.method), escape(c.dataset), escape(c.task or ""), str(c.seed), o.status,
                      escape(o.record or ((o.error or "").splitlines() or [""])[0]))
    console.print(table)
    console.print(f"{counts['ran']} ran, {counts['skipped']} skipped (already stored), {counts['failed']} failed")
    return 1 if counts["failed"] else 0


def _cell_progress(console, total: int):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=console, transient=True, disable=not console.is_terminal)


def _cmd_rescore(args) -> int:
    from bench.results import Store
    from bench.runner import rescore

    store = Store(args.store)
    paths = [Path(p) for p in args.records] or [p for p, _ in store.records()]
    for path in paths:
        if store.get(path.stem) is None:
            raise ConfigError(f"no record {path.stem} in store {_rel(store.root)} (pass --store DIR)")
    console = _console()
    counts = {"unchanged": 0, "rescored": 0, "refused": 0}
    for path in paths:
        try:
            res = rescore(path, store, data_root=args.data_root)
        except ConfigError as exc:       # this record cannot be re-scored here; say why and go on with the rest
            counts["refused"] += 1
            console.print(f"[bold red]refused[/bold red]: {escape(str(exc))}", soft_wrap=True)
            continue
        state = "unchanged" if res.skipped else "rescored"
        counts[state] += 1
        console.print(f"{state}: {_rel(res.path)}", soft_wrap=True)
    console.print(", ".join(f"{n} {state}" for state, n in counts.items()) + f" of {len(paths)} records")
    return 1 if counts["refused"] else 0


def _cmd_compare(args) -> int:
    from rich.table import Table

    from bench.compare import check_paths, compare_paths

    if args.check:
        console = _console()
        checks = check_paths(Path(args.a), Path(args.b))
        colour = {"identical": "green", "within tolerance": "green", "differs": "bold red", "other key": "yellow",
                  "missing": "yellow"}
        for c in checks:
            word = "reproduced" if c.ok else "NOT reproduced"
            console.print(f"[{colour[c.status]}]{word}[/{colour[c.status]}] {c.cell}: {c.status}, {escape(c.detail)}",
                          soft_wrap=True)
        bad = [c for c in checks if not c.ok]
        console.print(f"{len(checks) - len(bad)} of {len(checks)} cells of {args.b} reproduce {args.a}", soft_wrap=True)
        return 1 if bad else 0
    diffs = compare_paths(Path(args.a), Path(args.b))
    table = Table("cell", "metric", "A", "B", "B - A", "better", "95% CIs", title=f"A = {args.a}   B = {args.b}")
    for d in diffs:
        fmt = (lambda v: "–" if v is None else f"{v:.4g}")
        overlap = {True: "overlap", False: "[bold]disjoint[/bold]", None: "–"}[d.ci_overlap]
        table.add_row(escape(d.cell), escape(f"{d.metric} ({d.unit})"), fmt(d.a), fmt(d.b), fmt(d.delta), d.better,
                      overlap)
    _console().print(table)
    return 0


def _cmd_latency_check(args) -> int:
    from rich.table import Table

    from bench.latency_gate import DEFAULT_LATENCY_BASELINE, check, update

    baseline = Path(args.baseline) if args.baseline else DEFAULT_LATENCY_BASELINE
    console = _console()
    if args.update:
        n = update(Path(args.bench_json), baseline)
        console.print(f"latency baseline {baseline} now holds {n} medians for this machine")
        return 0
    same_machine, findings = check(Path(args.bench_json), baseline, ratio=args.ratio)
    table = Table("benchmark", "baseline (ms)", "now (ms)", "ratio", "status", title=f"latency check ({args.ratio:g}x)")
    for f in findings:
        table.add_row(escape(f.name.split("::")[-1]), "–" if f.baseline_ms is None else f"{f.baseline_ms:.4g}",
                      f"{f.current_ms:.4g}", "–" if f.ratio is None else f"{f.ratio:.2f}", f.status)
    console.print(table)
    slow = [f for f in findings if f.status == "slower"]
    if not same_machine:
        console.print("another kind of machine than the baseline's: reported, not gated")
        return 0
    if slow:
        console.print(f"[bold red]{len(slow)} benchmark(s) more than {args.ratio:g}x slower than the stored run[/bold red]")
        return 1
    console.print("[green]latency within the allowed ratio[/green]")
    return 0


def _load_record(store, run: str):
    from bench.errors import StoreError
    from bench.results import read_record

    path = Path(run)
    if not path.is_file():
        path = store.records_dir / (run if run.endswith(".json") else f"{run}.json")
    if not path.is_file():
        raise StoreError(f"no run record {run!r} (give a record file or a cell name from {store.records_dir})")
    return path, read_record(path)


def _cmd_export(args) -> int:
    from bench.results import Store
    from bench.runner import prepared_episodes

    store = Store(args.store)
    console = _console()
    if args.format == "mcap":
        from bench.io.mcap_io import export_run_mcap

        if not args.run:
            raise ConfigError("bench export mcap needs --run RECORD (a stored run to write beside its ground truth)")
        path, record = _load_record(store, args.run)
        out = Path(args.out or f"{path.stem}.mcap")
        written = export_run_mcap(store, path, out, episodes=prepared_episodes(record, data_root=args.data_root))
        console.print(f"wrote {_rel(Path(written))} (open it in Foxglove)")
        return 0
    from bench.io.lerobot_io import export_lerobot

    preds = None
    if args.run:
        path, record = _load_record(store, args.run)
        episodes = prepared_episodes(record, data_root=args.data_root)
        preds = store.load_predictions(record)
        name = f"{record.key['dataset']}-{record.key['method']}"
    else:
        if not args.dataset:
            raise ConfigError("bench export lerobot needs a DATASET or --run RECORD")
        from bench.registries import datasets

        ds = datasets.get(args.dataset)(root=args.data_root)
        episodes = [ep for _, test in ds.folds(args.split) for ep in test] if args.split else ds.episodes()
        name = args.dataset
    if not args.out:
        raise ConfigError("bench export lerobot needs --out DIR (a folder that does not exist yet)")
    fps = {round(ep.fps) for ep in episodes}
    if len(fps) != 1:
        raise ConfigError(f"LeRobot needs one frame rate; the episodes have {sorted(fps)}")
    root = export_lerobot(episodes, Path(args.out), args.repo_id or f"hri-bench/{name}", fps=fps.pop(),
                          predictions=preds)
    console.print(f"wrote a LeRobotDataset with {len(episodes)} episodes to {_rel(Path(root))}")
    return 0


def _cmd_leaderboard(args) -> int:
    from bench.leaderboard import build, tables
    from bench.results import Store

    store = Store(args.store)
    # default: leaderboards/ for the committed store, else a leaderboards/ folder inside the store given
    out = Path(args.out) if args.out else (store.root.parent if args.store is None else store.root / "leaderboards")
    console = _console()
    if args.print:
        from rich.console import Console
        from rich.table import Table

        console = Console(highlight=False, width=max(console.width, 150))  # tables are wide; let them be
        tabs = tables(store, out)
        if not tabs:
            console.print("the store is empty: run `bench suite default` first")
        for t in tabs:
            table = Table(*[c for c in t.columns if c != "record"], title=f"{t.task} on {t.dataset}")
            for row in t.rows:
                # the terminal shows the CI of the primary metric only; the files keep all of them
                cells = [c.split(" [")[0] if 3 <= i < len(row) - 5 else c for i, c in enumerate(row)]
                table.add_row(*(escape(c) for c in cells[:-1]))
            console.print(table)
        return 0
    written = build(store, out)
    console.print(f"wrote {len(written)} files under {out} from {store.root}")
    return 0


def _cmd_regress(args) -> int:
    from rich.table import Table

    from bench.regress import DEFAULT_BASELINE, compare, update_baseline
    from bench.results import Store

    store = Store(args.store)
    baseline = Path(args.baseline) if args.baseline else DEFAULT_BASELINE
    console = _console()
    if args.update:
        n = update_baseline(store, baseline)
        console.print(f"baseline {baseline} now tracks {n} metrics from {store.root}")
        return 0
    findings = compare(store, baseline)
    failed = [f for f in findings if f.failed]
    shown = findings if args.verbose else failed
    if shown:
        table = Table("cell", "metric", "baseline", "current", "tolerance", "status",
                      title=f"regression gate: {baseline}")
        for f in shown:
            colour = "bold red" if f.failed else {"ok": "green", "improved": "cyan"}.get(f.status, "white")
            table.add_row(escape(f.cell), escape(f.metric), f"{f.baseline:.6g}",
                          "–" if f.current is None else f"{f.current:.6g}", f"{f.tolerance:.3g} ({f.direction} is better)",
                          f"[{colour}]{f.status}[/{colour}]")
        console.print(table)
    for note in dict.fromkeys(f.note for f in failed if f.note):
        console.print(f"[bold red]{escape(note)}[/bold red]", soft_wrap=True)
    if failed:
        console.print(f"[bold red]{len(failed)} of {len(findings)} tracked metric(s) regressed, are missing or "
                      f"unreadable[/bold red]")
        return 1
    improved = sum(f.status == "improved" for f in findings)
    console.print(f"[green]all {len(findings)} tracked metrics within tolerance[/green]"
                  + (f" ({improved} improved)" if improved else "") + ("" if args.verbose else "; --verbose lists them"))
    return 0


def _cmd_data(args) -> int:
    from rich.table import Table

    from bench.registries import datasets

    info = datasets.get(args.name)(root=args.root).info()
    table = Table("field", "value", title=f"dataset {info.name}")
    for field in ("root", "revision", "episodes", "subjects", "classes", "frames", "fps", "synthetic", "splits"):
        value = getattr(info, field)
        if isinstance(value, tuple):
            value = f"{len(value)}: " + ", ".join(str(v) for v in value[:12]) + (" ..." if len(value) > 12 else "")
        table.add_row(field, escape(str(value)))
    _console().print(table)
    return 0


def _cmd_verify(args) -> int:
    from bench.datasets.synthetic.manifest import MANIFEST, update_manifest, verify

    console = _console()
    if args.update:
        if args.names or args.root:
            raise ConfigError("--update regenerates every registered simulated set; give no names and no --root")
        revs = update_manifest()
        console.print(f"{_rel(MANIFEST)} now holds {len(revs)} revisions: "
                      + ", ".join(f"{k} {v}" for k, v in revs.items()))
        return 0
    checks = verify(args.names, root=args.root)
    for c in checks:
        status = "matches the manifest" if c.ok else (
            "not in the manifest" if c.expected is None else f"DIFFERS: the manifest expects {c.expected}")
        colour = "green" if c.ok else "bold red"
        console.print(f"{c.name:<13} {c.revision}  [{colour}]{status}[/{colour}]", soft_wrap=True)
    bad = [c for c in checks if not c.ok]
    if bad:
        console.print(f"[bold red]{len(bad)} of {len(checks)} simulated set(s) differ from {_rel(MANIFEST)}[/bold red]; "
                      "`bench data info NAME` shows where each was read from")
        return 1
    console.print(f"[green]all {len(checks)} simulated set(s) at the revision of {_rel(MANIFEST)}[/green]")
    return 0


def _cmd_synth(args) -> int:
    from bench.datasets.synthetic.synth import synth

    out = synth(args.name, Path(args.out), subjects=args.subjects, reps=args.reps, seed=args.seed)
    _console().print(f"wrote simulated {args.name} to {_rel(out)}; read it with "
                     f"`bench data info {args.name} --root {_rel(out)}`")
    return 0


def _cmd_score(args) -> int:
    try:
        from bench.score import SCORERS, format_text
    except ImportError as exc:
        raise BenchError(f"scoring is not available in this install ({exc})") from None
    if args.metric not in SCORERS:
        raise BenchError(f"unknown scorer {args.metric!r} (scorers: {', '.join(SCORERS)})")
    stats = SCORERS[args.metric](Path(args.gt), Path(args.results))
    print(json.dumps(stats, indent=2) if args.json else format_text(stats))
    return 0


def _numbers(text: str, flag: str, kind: type = float) -> tuple:
    """``"0.1,0.2"`` -> ``(0.1, 0.2)`` (empty entries skipped); a bad entry is a user error naming ``flag``."""
    try:
        return tuple(kind(v) for v in text.split(",") if v.strip())
    except ValueError:
        what = "integers" if kind is int else "numbers"
        raise ConfigError(f"{flag} takes comma-separated {what}, got {text!r}") from None


def _cmd_sweep_sensors(args) -> int:
    import time

    from bench.analysis.fusion_sensors import print_report, sweep_sensors, write_outputs
    from bench.registries import baselines, datasets

    methods = [baselines.get(m.strip()) for m in args.methods.split(",") if m.strip()]
    ds = datasets.get(args.dataset)(root=args.data_root)
    episodes = (ds.episodes() if args.split is None
                else list({ep.id: ep for _, test in ds.folds(args.split) for ep in test}.values()))
    t0 = time.perf_counter()
    result = sweep_sensors(episodes, methods, dataset=args.dataset, dataset_revision=ds.revision,
                           noise=_numbers(args.noise, "--noise"), drift=_numbers(args.drift, "--drift"),
                           seeds=tuple(_seed_list(args.seeds)),
                           reference=args.reference, progress=True)
    written = write_outputs(result, Path(args.out), time.perf_counter() - t0)
    console = _console()
    if result.recorded_streams_set_aside:
        console.print(f"note: {result.recorded_streams_set_aside} episodes of {args.dataset} ship recorded streams; "
                      f"the sweep set them aside and simulated both streams from the ground truth")
    print_report(result, console)
    console.print("wrote " + ", ".join(_rel(p) for p in written))
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with the project's one-line error: ``error: ...`` and exit 2 (``bench CMD --help`` for usage)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        print(f"error: {self.prog}: {message} (see `{self.prog} --help`)", file=sys.stderr)
        raise SystemExit(2)


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _seed_list(text: str, flag: str = "--seeds") -> list[int]:
    """``"0,1,2"`` -> ``[0, 1, 2]``: non-negative integers, at least one, no repeats."""
    values = _numbers(text, flag, int)
    if not values:
        raise ConfigError(f"{flag} takes comma-separated integers >= 0, got {text!r}")
    if any(v < 0 for v in values) or len(set(values)) != len(values):
        raise ConfigError(f"{flag} takes distinct integers >= 0, got {text!r}")
    return list(values)


def _store_path(text: str | None) -> str | None:
    if text is not None and not text.strip():
        raise ConfigError("--store expects a folder path, got an empty string")
    return text


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="bench", description="hri-bench: benchmark harness for perceiving people in HRI")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ls = sub.add_parser("ls", help="list registered datasets, baselines, metrics or tasks")
    ls.add_argument("what", choices=["datasets", "baselines", "metrics", "tasks"])
    ls.set_defaults(fn=_cmd_ls)

    def store_opts(sp):
        sp.add_argument("--store", default=None, help="results store folder (default leaderboards/results)")
        sp.add_argument("--force", action="store_true", help="run cells again even if the store holds them")

    run = sub.add_parser("run", help="run one cell and store its record")
    run.add_argument("method")
    run.add_argument("dataset")
    run.add_argument("--task", default=None, help="task (default: the method's only task)")
    run.add_argument("--split", default=None, help="split protocol (default: the task's)")
    run.add_argument("--seed", type=_seed, default=0)
    run.add_argument("--limit", type=int, default=None, help="first K test episodes only")
    run.add_argument("--preset", default=None, help="a config preset of the method, e.g. full (the paper's sizes)")
    run.add_argument("--pretrain-on", default=None, metavar="DATASET[:SPLIT]",
                     help="learn from this dataset first (every episode, or the training side of SPLIT), retargeted "
                          "to the tested layout; the tested split's training folds then fine-tune, where it has any")
    run.add_argument("--data-root", default=None, help="dataset folder (default $BENCH_DATA/NAME or the shipped sample)")
    store_opts(run)
    run.set_defaults(fn=_cmd_run)

    suite = sub.add_parser("suite", help="run a declared list of cells")
    suite.add_argument("name")
    store_opts(suite)
    suite.set_defaults(fn=_cmd_suite)

    grid = sub.add_parser("grid", help="run many cells through an executor (local process pool or Ray)")
    grid.add_argument("--suite", default=None, help="run a declared suite's cells")
    grid.add_argument("--methods", default=None, help="comma-separated method names")
    grid.add_argument("--datasets", default=None, help="comma-separated dataset names")
    grid.add_argument("--seeds", default="0", help="comma-separated seeds (default 0)")
    grid.add_argument("--task", default=None)
    grid.add_argument("--split", default=None)
    grid.add_argument("--limit", type=int, default=None)
    grid.add_argument("--executor", default="local", choices=["local", "ray"])
    grid.add_argument("--workers", type=int, default=None, help="parallel cells (default: CPU count)")
    grid.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    grid.add_argument("--keep-going", action="store_true", help="record failed cells under failures/ and go on")
    grid.add_argument("--data-root", default=None)
    store_opts(grid)
    grid.set_defaults(fn=_cmd_grid)

    rs = sub.add_parser("rescore", help="recompute metrics from stored predictions (no inference)")
    rs.add_argument("records", nargs="*", help="record files (default: every record in the store)")
    rs.add_argument("--store", default=None)
    rs.add_argument("--data-root", default=None)
    rs.set_defaults(fn=_cmd_rescore)

    cmp_ = sub.add_parser("compare", help="per-metric differences of two records or two stores, CI overlap")
    cmp_.add_argument("a", help="a record JSON or a store folder")
    cmp_.add_argument("b", help="a record JSON or a store folder")
    cmp_.add_argument("--check", action="store_true",
                      help="one line per cell of B: does it reproduce A within tolerance (exit 1 if not)")
    cmp_.set_defaults(fn=_cmd_compare)

    lc = sub.add_parser("latency-check", help="compare pytest-benchmark medians with the stored latency run")
    lc.add_argument("bench_json", help="a pytest-benchmark --benchmark-json file")
    lc.add_argument("--baseline", default=None, help="default leaderboards/latency_baseline.json")
    lc.add_argument("--ratio", type=float, default=3.0, help="fail beyond this slowdown (default 3)")
    lc.add_argument("--update", action="store_true", help="store this run as the baseline for this machine")
    lc.set_defaults(fn=_cmd_latency_check)

    ex = sub.add_parser("export", help="write a run or a dataset as MCAP (Foxglove) or a LeRobotDataset")
    ex.add_argument("format", choices=["mcap", "lerobot"])
    ex.add_argument("dataset", nargs="?", default=None, help="(lerobot) a dataset to export without a run")
    ex.add_argument("--run", default=None, help="a stored run: record file or cell name")
    ex.add_argument("--out", default=None, help="output file (mcap) or new folder (lerobot)")
    ex.add_argument("--split", default=None, help="(lerobot, with DATASET) only this split's test episodes")
    ex.add_argument("--repo-id", default=None, help="(lerobot) dataset repo id (default hri-bench/NAME)")
    ex.add_argument("--store", default=None)
    ex.add_argument("--data-root", default=None)
    ex.set_defaults(fn=_cmd_export)

    lb = sub.add_parser("leaderboard", help="rebuild leaderboards/README.md and CSVs from the store")
    lb.add_argument("--store", default=None)
    lb.add_argument("--out", default=None, help="output folder (default: leaderboards/ for the committed store, else STORE/leaderboards)")
    lb.add_argument("--print", action="store_true", help="print the tables instead of writing files")
    lb.set_defaults(fn=_cmd_leaderboard)

    rg = sub.add_parser("regress", help="compare the store with the baseline; exit 1 on a regression")
    rg.add_argument("--store", default=None)
    rg.add_argument("--baseline", default=None, help="baseline JSON (default leaderboards/baseline.json)")
    rg.add_argument("--update", action="store_true", help="rewrite the baseline from the store")
    rg.add_argument("--verbose", action="store_true", help="list every tracked metric, not only the failing ones")
    rg.set_defaults(fn=_cmd_regress)

    sw = sub.add_parser("sweep-sensors", help="fusion: re-simulate the delayed stream over noise levels and "
                                             "find where each filter stops beating hold-last")
    sw.add_argument("--dataset", default="aistpp")
    sw.add_argument("--split", default=None, help="take the test episodes of this split (default: every episode)")
    sw.add_argument("--data-root", default=None)
    sw.add_argument("--methods", default="hold-last,ekf,ekf-ca", help="training-free fusion methods, comma-separated")
    sw.add_argument("--reference", default="hold-last")
    sw.add_argument("--noise", default="0.0025,0.005,0.01,0.015,0.02,0.03,0.05",
                    help="white noise of the phone stream, metres per axis, comma-separated")
    sw.add_argument("--drift", default="0,0.01,0.02", help="AR(1) drift of the phone stream, metres per axis")
    sw.add_argument("--seeds", default="0,1,2")
    sw.add_argument("--out", default="leaderboards/analysis", help="folder for fusion_sensors.{csv,json,png}")
    sw.set_defaults(fn=_cmd_sweep_sensors)

    data = sub.add_parser("data", help="dataset tools")
    dsub = data.add_subparsers(dest="data_command", required=True, metavar="SUBCOMMAND")
    info = dsub.add_parser("info", help="episodes, subjects, classes, frames and revision of a dataset")
    info.add_argument("name")
    info.add_argument("--root", "--data-root", dest="root", default=None,
                      help="the dataset's folder (default: --data-root's rule: $BENCH_DATA/NAME, else the sample)")
    info.set_defaults(fn=_cmd_data)
    ver = dsub.add_parser("verify", help="check simulated sets against datasets/synthetic/revisions.json")
    ver.add_argument("names", nargs="*", metavar="NAME", help="registered *-sim sets (default: all)")
    ver.add_argument("--root", default=None, help="verify the folder at DIR instead of the cached copy (one NAME)")
    ver.add_argument("--update", action="store_true", help="regenerate every set and rewrite the manifest")
    ver.set_defaults(fn=_cmd_verify)
    syn = dsub.add_parser("synth", help="write a simulated dataset in its real on-disk format")
    syn.add_argument("name", help="kard, cad60, service, gestures, dance, dlsam or aistpp (or a registered *-sim name)")
    syn.add_argument("--out", required=True, help="a new folder")
    syn.add_argument("--subjects", type=int, default=4)
    syn.add_argument("--reps", type=int, default=2)
    syn.add_argument("--seed", type=_seed, default=0)
    syn.set_defaults(fn=_cmd_synth)

    sc = sub.add_parser("score", help="score standard files, e.g. COCO keypoint GT and results JSON")
    sc.add_argument("metric", help="coco-keypoints (GT.json RESULTS.json) or mpii (mpii_gt_val.mat pred.mat)")
    sc.add_argument("gt")
    sc.add_argument("results")
    sc.add_argument("--json", action="store_true")
    sc.set_defaults(fn=_cmd_score)
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if hasattr(args, "store"):
            _store_path(args.store)
        return args.fn(args)
    except BenchError as exc:
        message = " ".join(str(exc).split())        # one line, whatever the message holds
        if len(message) > 500:                      # never echo a whole bad input
            message = message[:480] + " ... (truncated)"
        print(f"error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted; the store keeps only complete records", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
