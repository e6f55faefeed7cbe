"""`bench sweep-sensors`: fusion filters over re-simulated sensor noise."""

from __future__ import annotations

from pathlib import Path

from bench.cli.common import new_console, numbers, rel_path, seed_list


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
