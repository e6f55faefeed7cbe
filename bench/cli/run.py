"""`bench run`, `suite`, `grid` and `rescore`: compute cells and store their records."""

from __future__ import annotations

import re
import time
from pathlib import Path

from bench.cli.common import (escape, json_flag, named_records, new_console, print_json, record_store, rel_path,
                              seed_arg, seed_list)
from bench.core.errors import ConfigError


_CATEGORY = re.compile(r"; category [^;]+")     # the per-category rows name their category: one note serves all


def _metrics_table(record, title: str):
    """The metrics of one record: every row names its metric in words (``mpjpe@100ms[dance]``) and points at
    its protocol note, each note printed once; columns fit 80 characters."""
    from rich import box
    from rich.table import Table

    table = Table(title=escape(title), box=box.SIMPLE_HEAD, pad_edge=False)
    for col in ("metric", "value", "95% CI", "n", "unit"):
        table.add_column(col, no_wrap=True)
    protocols: list[str] = []
    for m in record.metrics:
        note = _CATEGORY.sub("", m.protocol)
        if note not in protocols:
            protocols.append(note)
        ci = f"[{m.ci_low:.4f}, {m.ci_high:.4f}]" if m.ci_low is not None else "–"
        table.add_row(escape(f"{m.name} ({protocols.index(note) + 1})"), f"{m.value:.4f}", escape(ci), str(m.n),
                      escape(m.unit))
    if record.latency is not None:
        lat = record.latency
        table.add_row("latency p50 / p95", f"{lat.p50_ms:.3f} / {lat.p95_ms:.3f}", "–",
                      str(lat.iterations), "ms")
    notes = [f"({i + 1}) {p}" for i, p in enumerate(protocols)]
    units = sorted({m.unit_of_analysis for m in record.metrics if m.unit_of_analysis})
    if units:
        notes.append(f"n: number of bootstrap units ({', '.join(units)})")
    if record.latency is not None:
        from bench.run.store import latency_protocol

        notes.append(f"latency ({record.latency.what}): {latency_protocol(record.latency)}")
    table.caption = escape("\n".join(notes))
    table.caption_justify = "left"
    return table


def _run_one(cell, args, console) -> int:
    from bench.run.runner import run_cell

    as_json = getattr(args, "json", False)
    result = run_cell(cell.method, cell.dataset, task=cell.task, split=cell.split, seed=cell.seed,
                      limit=cell.limit, store=args.store, force=args.force, data_root=getattr(args, "data_root", None),
                      progress=console.is_terminal and not as_json, preset=cell.preset, pretrain=cell.pretrain,
                      stream=cell.stream)
    if as_json:
        import json

        from bench.run.store import record_to_json

        print_json({"record": str(result.path), "skipped": result.skipped,
                    **json.loads(record_to_json(result.record))})
        return 0
    k = result.record.key
    title = f"{k.method} on {k.dataset} ({k.task}, split {k.split}, seed {k.seed})"
    if k.pretrain:
        title += f", pre-trained on {k.pretrain.dataset}"
    streaming = (result.record.extras or {}).get("streaming") if k.stream else None
    if streaming:
        title += (f", streamed at {streaming['latency_ms']:.3g} ms per step ({k.stream}; outputs "
                  f"{streaming['staleness_ms']:.3g} ms old on average)")
    if result.skipped:
        console.print(f"[dim]skipped {escape(title)}: the store already holds this cell ({escape(str(result.path))}); "
                      f"--force runs it again[/dim]", soft_wrap=True)
    console.print(_metrics_table(result.record, title))
    if not result.skipped:
        console.print(f"record: {escape(rel_path(result.path))}", soft_wrap=True)   # a path is never wrapped
    return 0


def _cmd_run(args) -> int:
    from bench.run.runner import Cell

    cell = Cell(method=args.method, dataset=args.dataset, task=args.task, split=args.split, seed=args.seed,
                limit=args.limit, preset=args.preset, pretrain=args.pretrain_on, stream=args.stream)
    return _run_one(cell, args, new_console())


def _cmd_suite(args) -> int:
    from bench.run.suites import get_suite

    console = new_console()
    cells = get_suite(args.name)
    for i, cell in enumerate(cells, start=1):
        console.rule(f"[{i}/{len(cells)}] {cell.method} · {cell.dataset}")
        _run_one(cell, args, console)
    return 0


def _cmd_grid(args) -> int:
    from rich.table import Table

    from bench.run.grid import expand, fitting, over_seeds, run_grid

    started = time.perf_counter()          # the summary's wall time: planning (which may generate sets) and cells
    if args.suite:
        from bench.run.suites import get_suite

        cells = list(get_suite(args.suite))
        if args.seeds is not None:
            # seeded methods at every seed; the others once, since their predictions do not depend on it
            cells = over_seeds(cells, seed_list(args.seeds))
    else:
        if not args.methods or not args.datasets:
            raise ConfigError("bench grid needs --suite NAME, or --methods and --datasets")
        cells = expand(args.methods.split(","), args.datasets.split(","),
                       seeds=seed_list("0" if args.seeds is None else args.seeds), task=args.task, split=args.split,
                       limit=args.limit)
    console = new_console()
    cells, misfits = fitting(cells)
    for cell, why in misfits:
        console.print(f"[yellow]left out[/yellow] {escape(cell.method)} x {escape(cell.dataset)}: {escape(why)}",
                      soft_wrap=True)
    no_zoo = sum(why.startswith("no zoo checkpoint") for _, why in misfits)
    if len(misfits) > no_zoo:
        console.print(f"{len(misfits) - no_zoo} method x dataset pair(s) left out: no task in common", soft_wrap=True)
    if no_zoo:
        console.print(f"{no_zoo} zoo cell(s) left out: the zoo has no checkpoint at that seed (bench train makes one)",
                      soft_wrap=True)
    counts = {"ran": 0, "skipped": 0, "failed": 0}
    from bench.core.progress import progress_bar

    progress = progress_bar(console=console)
    t0 = time.perf_counter()
    with progress:
        bar = progress.add_task("cells", total=len(cells))

        def on_outcome(o) -> None:
            counts[o.status] += 1
            progress.advance(bar)

        outcomes = run_grid(cells, store=args.store, executor=args.executor, workers=args.workers,
                            address=args.address, force=args.force, keep_going=args.keep_going,
                            data_root=args.data_root, on_outcome=on_outcome)
    wall = time.perf_counter() - started
    from bench.run.grid import grid_summary
    from bench.run.store import Store

    about = {"suite": args.suite, "seeds": args.seeds, "workers": args.workers, "executor": args.executor,
             "planning_s": round(t0 - started, 3)}
    summ = grid_summary(outcomes, Store(args.store), wall, about)
    table = Table("method", "dataset", "task", "seed", "status", "models (folds)", "record / error", title="grid")
    for o, row in zip(outcomes, summ["cells"]):
        c = o.cell
        table.add_row(escape(c.method), escape(c.dataset), escape(c.task or ""), str(c.seed), o.status,
                      escape(str(row["fits"] or "")), escape(o.record or ((o.error or "").splitlines() or [""])[0]))
    console.print(table)
    folds = ", ".join(f"{n} {how}" for how, n in summ["folds"].items()) or "none"
    console.print(f"{counts['ran']} ran, {counts['skipped']} skipped (already stored), {counts['failed']} failed "
                  f"in {wall:.0f} s; folds of the cells that ran: {folds}", soft_wrap=True)
    if args.summary:
        import json

        from bench.core.files import atomic_write_bytes

        atomic_write_bytes(Path(args.summary), (json.dumps(summ, indent=1, sort_keys=True) + "\n").encode())
        console.print(f"summary: {rel_path(Path(args.summary))}", soft_wrap=True)
    return 1 if counts["failed"] else 0


def _cmd_rescore(args) -> int:
    from bench.run.store import Store
    from bench.run.runner import rescore

    store = Store(record_store(args.records, args.store))     # record files: their own store
    paths = named_records(store, args.records) or [p for p, _ in store.records()]
    console = new_console()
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
        console.print(f"{state}: {rel_path(res.path)}", soft_wrap=True)
    console.print(", ".join(f"{n} {state}" for state, n in counts.items()) + f" of {len(paths)} records")
    return 1 if counts["refused"] else 0


def add_parsers(sub) -> None:
    def store_opts(sp):
        sp.add_argument("--store", default=None, help="results store folder (default leaderboards/results)")
        sp.add_argument("--force", action="store_true", help="run cells again even if the store holds them")

    run = sub.add_parser("run", help="run one cell and store its record")
    run.add_argument("method")
    run.add_argument("dataset")
    run.add_argument("--task", default=None, help="task (default: the one task the method and the dataset share)")
    run.add_argument("--split", default=None, help="split protocol (default: the task's)")
    run.add_argument("--seed", type=seed_arg, default=0)
    run.add_argument("--limit", type=int, default=None, help="first K test episodes only")
    run.add_argument("--preset", default=None, help="a config preset of the method, e.g. full (the paper's sizes)")
    run.add_argument("--pretrain-on", default=None, metavar="DATASET[:SPLIT]",
                     help="learn from this dataset first (every episode, or the training side of SPLIT), retargeted "
                          "to the tested layout; the tested split's training folds then fine-tune, where it has any")
    run.add_argument("--stream", default=None, metavar="MODEL",
                     help="the streaming cell: the offline cell's outputs as they would arrive with a per-step time "
                          "of MODEL (measured: the cell's own median step time; fixed:MS; scaled:K, measured x K), "
                          "scored at every ground-truth frame with the newest output ready by then")
    run.add_argument("--data-root", default=None, help="dataset folder (default $BENCH_DATA/NAME or the shipped sample)")
    store_opts(run)
    json_flag(run)
    run.set_defaults(fn=_cmd_run)

    suite = sub.add_parser("suite", help="run a declared list of cells")
    suite.add_argument("name")
    store_opts(suite)
    suite.set_defaults(fn=_cmd_suite)

    grid = sub.add_parser("grid", help="run many cells through an executor (local process pool or Ray)")
    grid.add_argument("--suite", default=None, help="run a declared suite's cells")
    grid.add_argument("--methods", default=None, help="comma-separated method names")
    grid.add_argument("--datasets", default=None, help="comma-separated dataset names")
    grid.add_argument("--seeds", default=None,
                      help="comma-separated seeds (default 0); with --suite, methods whose output depends on the "
                           "seed run at each, the others once at seed 0")
    grid.add_argument("--task", default=None)
    grid.add_argument("--split", default=None)
    grid.add_argument("--limit", type=int, default=None)
    grid.add_argument("--executor", default="local", choices=["local", "ray"])
    grid.add_argument("--workers", type=int, default=None, help="parallel cells (default: CPU count)")
    grid.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    grid.add_argument("--keep-going", action="store_true", help="record failed cells under failures/ and go on")
    grid.add_argument("--data-root", default=None)
    grid.add_argument("--summary", default=None, metavar="FILE",
                      help="write the grid's wall time, each cell's status, run time and how its folds' models were "
                           "made (trained, loaded from the checkpoint cache, zoo) to FILE as JSON")
    store_opts(grid)
    grid.set_defaults(fn=_cmd_grid)

    rs = sub.add_parser("rescore", help="recompute metrics from stored predictions (no inference)")
    rs.add_argument("records", nargs="*", help="record files (default: every record in the store)")
    rs.add_argument("--store", default=None)
    rs.add_argument("--data-root", default=None)
    rs.set_defaults(fn=_cmd_rescore)
