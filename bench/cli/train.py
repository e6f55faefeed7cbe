"""`bench train`: train a method into the model zoo (checkpoint, card, training curve), resuming a saved run."""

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
