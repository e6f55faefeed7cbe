"""`bench sweep-sensors` (fusion filters over re-simulated sensor noise) and `bench deadline` (streaming scores
of stored cells against the per-step compute time)."""

from __future__ import annotations

from pathlib import Path

from bench.cli.common import new_console, numbers, rel_path, seed_list
from bench.tasks.streaming import DEFAULT_LATENCIES_MS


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


def _cmd_deadline(args) -> int:
    import time

    from rich.markup import escape

    from bench.core.errors import ConfigError
    from bench.core.progress import progress_bar
    from bench.report.deadline import deadline_curve, print_report, write_outputs
    from bench.run.store import Store
    from bench.tasks.streaming import LatencyModel

    from bench.cli.common import record_store

    model = LatencyModel.parse(args.model)
    lats = numbers(args.latencies, "--latencies")
    store = Store(record_store(args.records, args.store))
    if args.records:
        paths = [Path(p) for p in args.records]
        for path in paths:
            if store.get(path.stem) is None:
                raise ConfigError(f"no record {path.stem} in store {rel_path(store.root)} (pass --store DIR)")
    else:   # every stored cell of the task; still-image sets are left out with a note
        from bench.tasks import task_impl

        if task_impl(args.task).streaming is None:
            raise ConfigError(f"--task {args.task}: streaming evaluation is not implemented for it yet (keypoints2d, "
                              "tracking, fusion)")
        paths = [p for p, r in store.records() if r.key.task == args.task]
    console = new_console()
    t0 = time.perf_counter()
    curves, skipped = [], []
    with progress_bar(console=console) as bar:
        job = bar.add_task("deadline curves", total=len(paths)) if bar is not None else None
        for path in paths:
            try:
                curves.append(deadline_curve(path, store, lats, model=model, data_root=args.data_root))
            except ConfigError as exc:
                if args.records:
                    raise
                skipped.append((store.get(path.stem).key.dataset, str(exc)))
            if bar is not None:
                bar.advance(job)
    if not curves:
        raise ConfigError("no record to draw a deadline curve of (video: keypoints2d on dance, dance-sim, "
                          "posetrack18; tracking on dance-sim)")
    print_report(curves, console)
    for ds in sorted({d for d, _ in skipped}):
        why = sorted({w for d, w in skipped if d == ds})
        n = sum(d == ds for d, _ in skipped)
        console.print(f"left out {n} record(s) on {ds}: {escape(why[0])}", soft_wrap=True)
    written = write_outputs(curves, Path(args.out), time.perf_counter() - t0)
    console.print("wrote " + ", ".join(rel_path(p) for p in written))
    return 0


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
    dl.add_argument("records", nargs="*", help="record files (default: every record of --task on video in the "
                                              "store)")
    dl.add_argument("--task", default="keypoints2d",
                    help="without RECORDs, the task whose records to stream: keypoints2d or fusion (from the "
                         "stored predictions) or tracking (each tracker re-run on the frames it would have started on, "
                         "minutes per record) (default: %(default)s)")
    dl.add_argument("--store", default=None, help="the store (default: leaderboards/results)")
    dl.add_argument("--data-root", default=None)
    dl.add_argument("--latencies", default=",".join(f"{x:g}" for x in DEFAULT_LATENCIES_MS),
                    help="the curve's per-step compute times, ms, comma-separated (default: %(default)s)")
    dl.add_argument("--model", default="measured",
                    help="the marked point's latency model: measured (the cell's median step time), fixed:MS or "
                         "scaled:K (default: %(default)s)")
    dl.add_argument("--out", default="leaderboards/analysis",
                    help="folder for deadline[_TASK].{json,csv} and the plots (default: %(default)s, the committed "
                         "analysis)")
    dl.set_defaults(fn=_cmd_deadline)
