"""`bench sweep-sensors` (fusion filters over re-simulated sensor noise), `bench deadline` (streaming scores
of stored cells against the per-step compute time), `bench early` and `bench spotting` (action labels from part
of each sequence, and on-line over continuous recordings)."""

from __future__ import annotations

from pathlib import Path

from bench.cli.common import new_console, numbers, rel_path, seed_list
from bench.tasks.streaming import DEFAULT_FRACTIONS, DEFAULT_LATENCIES_MS, SPOTTING_CONFIRM, SPOTTING_STRIDE_MS


def _cmd_sweep_sensors(args) -> int:
    import time

    from bench.report.fusion_sensors import print_report, sweep_sensors, write_outputs
    from bench.methods.registry import methods as registered
    from bench.datasets.registry import datasets

    methods = [registered.get(m.strip()) for m in args.methods.split(",") if m.strip()]
    ds = datasets.get(args.dataset)(root=args.data_root)
    episodes = (ds.episodes() if args.split is None
                else list({ep.id: ep for _, test in ds.folds(args.split) for ep in test}.values()))
    t0 = time.perf_counter()
    result = sweep_sensors(episodes, methods, dataset=args.dataset, dataset_revision=ds.revision,
                           noise=numbers(args.noise, "--noise"), drift=numbers(args.drift, "--drift"),
                           seeds=tuple(seed_list(args.seeds)),
                           reference=args.reference, progress=True)
    written = write_outputs(result, Path(args.out), time.perf_counter() - t0)
    console = new_console()
    if result.recorded_streams_set_aside:
        console.print(f"note: {result.recorded_streams_set_aside} episodes of {args.dataset} ship recorded streams; "
                      f"the sweep set them aside and simulated both streams from the ground truth")
    print_report(result, console)
    console.print("wrote " + ", ".join(rel_path(p) for p in written))
    return 0


def _curves(args, task: str, what: str, errors, make) -> tuple[list, list[tuple[str, str]], object, float]:
    """The curves ``make(path, store)`` draws of the named records, else of every ``task`` record in the store
    (those it cannot draw left out with why, by dataset), under a progress bar; ``(curves, left out, console,
    seconds)``. A named record that cannot be drawn is an error."""
    import time

    from bench.cli.common import named_records, record_store
    from bench.core.progress import progress_bar
    from bench.run.store import Store

    store = Store(record_store(args.records, args.store))
    paths = named_records(store, args.records) or [p for p, r in store.records() if r.key.task == task]
    console = new_console()
    t0 = time.perf_counter()
    curves, skipped = [], []
    with progress_bar(console=console) as bar:
        job = bar.add_task(what, total=len(paths)) if bar is not None else None
        for path in paths:
            try:
                curves.append(make(path, store))
            except errors as exc:
                if args.records:
                    raise
                skipped.append((store.get(path.stem).key.dataset, str(exc)))
            if bar is not None:
                bar.advance(job)
    return curves, skipped, console, time.perf_counter() - t0


def _report(curves, skipped, console, seconds: float, out: str, print_report, write_outputs) -> int:
    from rich.markup import escape

    print_report(curves, console)
    for ds in sorted({d for d, _ in skipped}):
        why = sorted({w for d, w in skipped if d == ds})
        n = sum(d == ds for d, _ in skipped)
        console.print(f"left out {n} record(s) on {ds}: {escape(why[0])}", soft_wrap=True)
    written = write_outputs(curves, Path(out), seconds)
    console.print("wrote " + ", ".join(rel_path(p) for p in written))
    return 0


def _cmd_deadline(args) -> int:
    from bench.core.errors import ConfigError
    from bench.report.deadline import deadline_curve, print_report, write_outputs
    from bench.tasks import task_impl
    from bench.tasks.streaming import LatencyModel

    model = LatencyModel.parse(args.model)
    lats = numbers(args.latencies, "--latencies")
    if not args.records and task_impl(args.task).streaming is None:
        raise ConfigError(f"--task {args.task}: streaming evaluation is not implemented for it yet (keypoints2d, "
                          "tracking, fusion)")
    curves, skipped, console, seconds = _curves(
        args, args.task, "deadline curves", ConfigError,
        lambda path, store: deadline_curve(path, store, lats, model=model, data_root=args.data_root))
    if not curves:   # still-image sets and the like are left out with a note
        raise ConfigError("no record to draw a deadline curve of (video: keypoints2d on dance, dance-sim, "
                          "posetrack18; tracking on dance-sim; fusion)")
    return _report(curves, skipped, console, seconds, args.out, print_report, write_outputs)


def _cmd_early(args) -> int:
    from bench.core.errors import BenchError, ConfigError
    from bench.report.early import early_curve, print_report, write_outputs

    fractions = numbers(args.fractions, "--fractions")
    curves, skipped, console, seconds = _curves(
        args, "action", "early-recognition curves", BenchError,
        lambda path, store: early_curve(path, store, fractions, data_root=args.data_root))
    if not curves:
        raise ConfigError("no action record to draw an early-recognition curve of")
    return _report(curves, skipped, console, seconds, args.out, print_report, write_outputs)


def _cmd_spotting(args) -> int:
    from bench.core.errors import BenchError, ConfigError
    from bench.report.spotting import print_report, spotting, write_outputs

    if not (args.stride_ms > 0 and args.stride_ms < float("inf")):
        raise ConfigError(f"--stride-ms: expected a time > 0 ms, got {args.stride_ms:g}")
    if args.confirm < 1:
        raise ConfigError(f"--confirm: expected a count >= 1, got {args.confirm}")
    results, skipped, console, seconds = _curves(
        args, "action", "gesture spotting", BenchError,
        lambda path, store: spotting(path, store, stride_ms=args.stride_ms, confirm=args.confirm,
                                     data_root=args.data_root))
    if not results:
        raise ConfigError("no action record to spot commands with")
    return _report(results, skipped, console, seconds, args.out, print_report, write_outputs)


def _store_args(p, default: str) -> None:
    p.add_argument("records", nargs="*", help=f"record files (default: {default})")
    p.add_argument("--store", default=None, help="the store (default: leaderboards/results)")
    p.add_argument("--data-root", default=None)


def add_parsers(sub) -> None:
    sw = sub.add_parser("sweep-sensors", help="fusion: re-simulate the delayed stream over noise levels and "
                                             "find where each filter stops beating hold-last")
    sw.add_argument("--dataset", default="aistpp", help="a fusion dataset (default: %(default)s)")
    sw.add_argument("--split", default=None, help="take the test episodes of this split (default: every episode)")
    sw.add_argument("--data-root", default=None)
    sw.add_argument("--methods", default="hold-last,ekf,ekf-ca",
                    help="training-free fusion methods, comma-separated (default: %(default)s)")
    sw.add_argument("--reference", default="hold-last",
                    help="the method the others must beat, one of --methods (default: %(default)s)")
    sw.add_argument("--noise", default="0.0025,0.005,0.01,0.015,0.02,0.03,0.05",
                    help="white noise of the phone stream, METRES per axis, comma-separated (default: %(default)s); "
                         "the report shows centimetres")
    sw.add_argument("--drift", default="0,0.01,0.02",
                    help="AR(1) drift of the phone stream, METRES per axis (default: %(default)s)")
    sw.add_argument("--seeds", default="0,1,2", help="simulation seeds, comma-separated (default: %(default)s)")
    sw.add_argument("--out", default="leaderboards/analysis",
                    help="folder for fusion_sensors.{csv,json,png} (default: %(default)s, the committed analysis)")
    sw.set_defaults(fn=_cmd_sweep_sensors)
    dl = sub.add_parser("deadline", help="streaming evaluation: each stored cell's score when its outputs arrive "
                                         "after a per-step compute time, from its stored predictions")
    _store_args(dl, "every record of --task on video in the store")
    dl.add_argument("--task", default="keypoints2d",
                    help="without RECORDs, the task whose records to stream: keypoints2d or fusion (from the "
                         "stored predictions) or tracking (each tracker re-run on the frames it would have started on, "
                         "minutes per record) (default: %(default)s)")
    dl.add_argument("--latencies", default=",".join(f"{x:g}" for x in DEFAULT_LATENCIES_MS),
                    help="the curve's per-step compute times, ms, comma-separated (default: %(default)s)")
    dl.add_argument("--model", default="measured",
                    help="the marked point's latency model: measured (the cell's median step time), fixed:MS or "
                         "scaled:K (default: %(default)s)")
    dl.add_argument("--out", default="leaderboards/analysis",
                    help="folder for deadline[_TASK].{json,csv} and the plots (default: %(default)s, the committed "
                         "analysis)")
    dl.set_defaults(fn=_cmd_deadline)
    ea = sub.add_parser("early", help="early recognition: each stored action cell's accuracy from the first 10 %%, "
                                      "20 %%, ... of every test sequence (the method re-run)")
    _store_args(ea, "every action record in the store")
    ea.add_argument("--fractions", default=",".join(f"{x:g}" for x in DEFAULT_FRACTIONS),
                    help="shares of each sequence observed, in (0, 1], comma-separated (default: %(default)s)")
    ea.add_argument("--out", default="leaderboards/analysis",
                    help="folder for early_action.{json,csv} and the plots (default: %(default)s, the committed "
                         "analysis)")
    ea.set_defaults(fn=_cmd_early)
    sp = sub.add_parser("spotting", help="gesture spotting: each stored action cell's classifier run on-line over "
                                         "the test recordings (commands caught, decision latency, false triggers "
                                         "per hour)")
    _store_args(sp, "every action record in the store")
    sp.add_argument("--stride-ms", type=float, default=SPOTTING_STRIDE_MS,
                    help="time between two decisions, ms (default: %(default)g)")
    sp.add_argument("--confirm", type=int, default=SPOTTING_CONFIRM,
                    help="consecutive equal decisions that fire a command (default: %(default)s)")
    sp.add_argument("--out", default="leaderboards/analysis",
                    help="folder for spotting_action.{json,csv} and the plots (default: %(default)s, the committed "
                         "analysis)")
    sp.set_defaults(fn=_cmd_spotting)
