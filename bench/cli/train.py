"""`bench train`: train a method into the model zoo (checkpoint, card, training curve), resuming a saved run;
`bench checkpoints`: the fitted models stored cells used, packed from one machine's cache for another's."""

from __future__ import annotations

from bench.cli.common import escape, new_console, rel_path, seed_arg


def _cmd_train(args) -> int:
    from pathlib import Path

    from bench.core.progress import progress_bar
    from bench.report.zoo import curve_png
    from bench.run.train import train

    console = new_console()
    zoo_dir = Path(args.out) if args.out else None
    with progress_bar(console=console) as progress:
        bar = progress.add_task(f"{args.method}: training", total=None)

        def on_step(done: int, total: int, loss: float) -> None:
            progress.update(bar, completed=done, total=total,
                            description=f"{args.method} on {args.dataset}: loss {loss:.4g}")

        try:
            result = train(args.method, args.dataset, split=args.split, preset=args.preset, seed=args.seed,
                           steps=args.steps, device=args.device, zoo_dir=zoo_dir, data_root=args.data_root,
                           save_every_s=args.save_every, on_step=on_step)
        except KeyboardInterrupt:
            console.print("interrupted: the run was saved; the same command continues it")
            return 130
    card = result.entry.card
    ckpt = result.entry.checkpoint
    curve_png(ckpt.with_name(card["curve"]), ckpt.with_name(card["plot"]),
              f"{card['method']} on {card['dataset']} ({card['split']}, train side), preset {card['preset']}, "
              f"seed {card['seed']}")
    how = f"resumed at step {result.resumed_at}, " if result.resumed_at else ""
    console.print(f"trained {escape(card['method'])} on {escape(card['dataset'])}: {card['steps']} steps "
                  f"({how}{result.steps_run} this run), loss {card['loss_first_100']:.4g} -> "
                  f"{card['loss_last_100']:.4g} (mean of the first / last 100), {card['wall_time_s']:.0f} s on "
                  f"{card['device']}", soft_wrap=True)
    console.print(f"checkpoint: {escape(rel_path(ckpt))} (sha256 {card['sha256'][:16]}..., "
                  f"{card['size_bytes'] / 1e6:.2f} MB); card: {escape(rel_path(ckpt.with_name(ckpt.stem + '.card.json')))}",
                  soft_wrap=True)
    return 0


def add_parsers(sub) -> None:
    tr = sub.add_parser("train", help="train a method into the model zoo (checkpoint + card + curve); resumes "
                                      "after an interruption")
    tr.add_argument("method")
    tr.add_argument("dataset")
    tr.add_argument("--split", default=None, help="single-fold split whose training side it learns from "
                                                  "(default: the task's where it has a training side, else the "
                                                  "dataset's one such split, e.g. random-80-20 for dance-sim)")
    tr.add_argument("--preset", default="zoo", help="config preset to train (default zoo: what --preset zoo cells load)")
    tr.add_argument("--seed", type=seed_arg, default=0)
    tr.add_argument("--steps", type=int, default=None, help="optimiser steps (default: the preset's)")
    tr.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    tr.add_argument("--save-every", type=float, default=60.0, metavar="SECONDS",
                    help="save the run for resuming this often (and on Ctrl-C / SIGTERM)")
    tr.add_argument("--out", default=None, help="zoo folder (default models/zoo)")
    tr.add_argument("--data-root", default=None, help="dataset folder (default $BENCH_DATA/NAME or the shipped sample)")
    tr.set_defaults(fn=_cmd_train)
    _add_checkpoints(sub)


def _records(args):
    """``(path, record)`` of the record files given, else of every record in the store."""
    from bench.cli.common import named_records, record_store
    from bench.run.store import Store

    store = Store(record_store(args.records, args.store))
    if not args.records:
        return store, store.records()
    return store, [(p, store.get(p.stem)) for p in named_records(store, args.records)]


def _cmd_checkpoints(args) -> int:
    from pathlib import Path

    from rich.table import Table

    from bench.core.cache import checkpoint_dir
    from bench.core.errors import ConfigError
    from bench.core.shipped import SHIPPED_DIR, shipped_dir
    from bench.run import checkpoints as ck

    console = new_console()
    if args.action == "install":
        if len(args.records) != 1:
            raise ConfigError("bench checkpoints install takes one pack file")
        counts = ck.install_pack(Path(args.records[0]))
        console.print(f"{counts['installed']} installed, {counts['replaced']} replaced (other contents), "
                      f"{counts['present']} already present in {rel_path(checkpoint_dir())}", soft_wrap=True)
        return 0
    store, recs = _records(args)
    files = ck.needed(recs)
    untracked = sum(ck.record_fits(r) is None for _, r in recs)
    if args.action == "list":
        table = Table("checkpoint", "MB", "records", "here", title=f"checkpoints of {len(recs)} record(s)")
        rows = ck.inventory(files)
        for r in rows:
            table.add_row(escape(str(r["file"])), f"{int(r['bytes'] or 0) / 1e6:.1f}", str(r["records"]), str(r["state"]))
        console.print(table)
        total = sum(int(r["bytes"] or 0) for r in rows)
        folder = shipped_dir()
        console.print(f"{len(rows)} checkpoint file(s), {total / 1e6:.1f} MB; "
                      f"{sum(r['state'] == 'present' for r in rows)} present in {rel_path(checkpoint_dir())}, "
                      f"{sum(r['state'] == 'shipped' for r in rows)} shipped in "
                      f"{rel_path(folder) if folder is not None else '(none: BENCH_SHIPPED=off)'}"
                      + (f"; {untracked} record(s) predate per-fold fits and name none" if untracked else ""),
                      soft_wrap=True)
        return 0
    if args.out is None and args.action == "pack":
        raise ConfigError("bench checkpoints pack needs --out FILE")
    if not files:
        raise ConfigError(f"the {len(recs)} record(s) name no checkpoint file (nothing was fitted through the cache"
                          + (f"; {untracked} predate per-fold fits" if untracked else "") + ")")
    from bench.core.provenance import git_state

    sha, dirty = git_state()
    about = {"git_sha": sha, "git_dirty": dirty, "store": rel_path(store.root), "records": len(recs)}
    if args.action == "ship":
        folder = Path(args.out) if args.out else SHIPPED_DIR
        manifest = ck.ship(files, folder, about=about, prune=not args.records)   # some records: keep the rest
        total = sum(int(e["bytes"]) for e in manifest["files"])
        console.print(f"{rel_path(folder)}: {len(manifest['files'])} checkpoint(s), {total / 1e6:.1f} MB, for "
                      f"{len(recs)} record(s); {manifest['written']} written, {manifest['removed']} removed",
                      soft_wrap=True)
        return 0
    manifest = ck.write_pack(files, Path(args.out), about=about)
    total = sum(int(e["bytes"]) for e in manifest["files"])
    console.print(f"wrote {rel_path(Path(args.out))}: {len(manifest['files'])} checkpoint(s), {total / 1e6:.1f} MB, "
                  f"for {len(recs)} record(s)", soft_wrap=True)
    return 0


def _add_checkpoints(sub) -> None:
    cp = sub.add_parser("checkpoints", help="the fitted models stored cells used: list them, pack them from this "
                                            "machine's cache, install a pack into another's, ship them with the "
                                            "checkout")
    cp.add_argument("action", choices=["list", "pack", "install", "ship"],
                    help="list: each checkpoint the records name and whether this cache or the shipped folder has "
                         "it; pack: write them to --out as one tar; install: put a pack's checkpoints into this "
                         "cache; ship: write them into the shipped folder (--out, default models/checkpoints) that "
                         "runs read when the cache lacks a model (the whole store: exactly its checkpoints; named "
                         "records: theirs added, the folder's others kept)")
    cp.add_argument("records", nargs="*", help="record files (default: every record in the store); for install, "
                                               "the pack file")
    cp.add_argument("--store", default=None, help="results store folder (default leaderboards/results)")
    cp.add_argument("--out", default=None, help="pack: the tar to write; ship: the folder (default models/checkpoints)")
    cp.set_defaults(fn=_cmd_checkpoints)
