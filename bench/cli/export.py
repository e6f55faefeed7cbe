"""`bench export mcap|coco-results|lerobot`: a stored run or a dataset in another tool's format."""

from __future__ import annotations

from pathlib import Path

from bench.cli.common import new_console, record_store, rel_path
from bench.core.errors import ConfigError


def _load_record(args):
    """``(store, record path, record)`` of ``--run``: a record file (read against its own store) or a cell name in
    ``--store``."""
    from bench.core.errors import StoreError
    from bench.run.store import Store, read_record

    store = Store(record_store([args.run], args.store))
    path = Path(args.run)
    if not path.is_file():
        path = store.records_dir / (args.run if args.run.endswith(".json") else f"{args.run}.json")
        if not path.is_file():
            raise StoreError(f"no run record {args.run!r} (give a record file, or a cell name from "
                             f"{store.records_dir})")
    return store, path, read_record(path)


def _cmd_export(args) -> int:
    from bench.run.store import Store
    from bench.run.runner import prepared_episodes

    console = new_console()
    if args.format in ("mcap", "coco-results"):
        from bench.report.export import export_coco_results, export_run_mcap

        if not args.run:
            raise ConfigError(f"bench export {args.format} needs --run RECORD (a stored run)")
        store, path, record = _load_record(args)
        episodes = prepared_episodes(record, data_root=args.data_root)
        if args.format == "mcap":
            written = export_run_mcap(store, record, Path(args.out or f"{path.stem}.mcap"), episodes=episodes)
            console.print(f"wrote {rel_path(Path(written))} (open it in Foxglove: 3D and Image panels)", soft_wrap=True)
        else:
            written = export_coco_results(store, record, Path(args.out or f"{path.stem}.results.json"),
                                          episodes=episodes)
            console.print(f"wrote {rel_path(Path(written))} (score it: bench score coco-keypoints GT.json "
                          f"{rel_path(Path(written))})", soft_wrap=True)
        return 0
    from bench.io.lerobot_io import export_lerobot

    preds = None
    store = Store(args.store)
    if args.run:
        store, path, record = _load_record(args)
        episodes = prepared_episodes(record, data_root=args.data_root)
        preds = store.load_predictions(record)
        name = f"{record.key.dataset}-{record.key.method}"
    else:
        if not args.dataset:
            raise ConfigError("bench export lerobot needs a DATASET or --run RECORD")
        from bench.datasets.registry import datasets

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
    console.print(f"wrote a LeRobotDataset with {len(episodes)} episodes to {rel_path(Path(root))}")
    return 0


def add_parsers(sub) -> None:
    ex = sub.add_parser("export", help="write a run or a dataset as MCAP (Foxglove), COCO results JSON or a "
                                       "LeRobotDataset")
    ex.add_argument("format", choices=["mcap", "coco-results", "lerobot"])
    ex.add_argument("dataset", nargs="?", default=None, help="(lerobot) a dataset to export without a run")
    ex.add_argument("--run", default=None, help="a stored run: a record file (read against its own store) or a "
                                                "cell name (in --store)")
    ex.add_argument("--out", default=None, help="output file (mcap: default RECORD.mcap, coco-results: default "
                                                "RECORD.results.json, in the current folder) or new folder (lerobot)")
    ex.add_argument("--split", default=None, help="(lerobot, with DATASET) only this split's test episodes")
    ex.add_argument("--repo-id", default=None, help="(lerobot) dataset repo id (default hri-bench/NAME)")
    ex.add_argument("--store", default=None)
    ex.add_argument("--data-root", default=None)
    ex.set_defaults(fn=_cmd_export)
