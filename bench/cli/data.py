"""`bench data info|verify|synth`: dataset tools."""

from __future__ import annotations

from pathlib import Path

from bench.cli.common import escape, json_flag, new_console, print_json, rel_path, seed_arg
from bench.core.errors import ConfigError


def _cmd_info(args) -> int:
    from rich.table import Table

    from bench.datasets.registry import datasets

    info = datasets.get(args.name)(root=args.root).info()
    if args.json:
        print_json(info)
        return 0
    table = Table("field", "value", title=f"dataset {info.name}")
    for field in ("root", "revision", "episodes", "subjects", "classes", "frames", "fps", "synthetic", "splits"):
        value = getattr(info, field)
        if isinstance(value, tuple):
            value = f"{len(value)}: " + ", ".join(str(v) for v in value[:12]) + (" ..." if len(value) > 12 else "")
        table.add_row(field, escape(str(value)))
    new_console().print(table)
    return 0


def _cmd_verify(args) -> int:
    from bench.sim.manifest import MANIFEST, update_manifest, verify

    console = new_console()
    if args.update:
        if args.names or args.root:
            raise ConfigError("--update regenerates every registered simulated set; give no names and no --root")
        revs = update_manifest()
        console.print(f"{rel_path(MANIFEST)} now holds {len(revs)} revisions: "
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
        console.print(f"[bold red]{len(bad)} of {len(checks)} simulated set(s) differ from {rel_path(MANIFEST)}[/bold red]; "
                      "`bench data info NAME` shows where each was read from")
        return 1
    console.print(f"[green]all {len(checks)} simulated set(s) at the revision of {rel_path(MANIFEST)}[/green]")
    return 0


def _cmd_synth(args) -> int:
    from bench.sim.synth import synth

    out = synth(args.name, Path(args.out), subjects=args.subjects, reps=args.reps, seed=args.seed)
    new_console().print(f"wrote simulated {args.name} to {rel_path(out)}; read it with "
                        f"`bench data info {args.name} --root {rel_path(out)}`")
    return 0


def add_parsers(sub) -> None:
    data = sub.add_parser("data", help="dataset tools")
    dsub = data.add_subparsers(dest="data_command", required=True, metavar="SUBCOMMAND")
    info = dsub.add_parser("info", help="episodes, subjects, classes, frames and revision of a dataset")
    info.add_argument("name")
    info.add_argument("--root", "--data-root", dest="root", default=None,
                      help="the dataset's folder (default: --data-root's rule: $BENCH_DATA/NAME, else the sample)")
    json_flag(info)
    info.set_defaults(fn=_cmd_info)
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
    syn.add_argument("--seed", type=seed_arg, default=0)
    syn.set_defaults(fn=_cmd_synth)
