"""`bench export mcap|lerobot`: a stored run or a dataset in another tool's format."""

from __future__ import annotations

from pathlib import Path

from bench.cli.common import new_console, rel_path
from bench.core.errors import ConfigError


def _load_record(store, run: str):
    from bench.core.errors import StoreError
    from bench.run.store import read_record

    path = Path(run)
    if not path.is_file():
        path = store.records_dir / (run if run.endswith(".json") else f"{run}.json")
    if not path.is_file():
        raise StoreError(f"no run record {run!r} (give a record file or a cell name from {store.records_dir})")
    return path, read_record(path)


def _cmd_export(args) -> int:
    from bench.run.store import Store
    from bench.run.runner import prepared_episodes

    store = Store(args.store)
    console = new_console()
    if args.format == "mcap":
        from bench.report.export import export_run_mcap

        if not args.run:
            raise ConfigError("bench export mcap needs --run RECORD (a stored run to write beside its ground truth)")
        path, record = _load_record(store, args.run)
        out = Path(args.out or f"{path.stem}.mcap")
        written = export_run_mcap(store, path, out, episodes=prepared_episodes(record, data_root=args.data_root))
        console.print(f"wrote {rel_path(Path(written))} (open it in Foxglove)")
        return 0
    from bench.io.lerobot_io import export_lerobot

    preds = None
    if args.run:
        path, record = _load_record(store, args.run)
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
