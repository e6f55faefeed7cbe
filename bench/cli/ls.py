"""`bench ls`: the registered datasets, methods, metrics and tasks."""

from __future__ import annotations

from bench.cli.common import json_flag, new_console, print_json


def _cmd_ls(args) -> int:
    from rich.table import Table

    if args.what == "tasks":
        from bench.tasks import TASKS

        if args.json:
            print_json([{"task": t.name, "primary": t.primary, "metrics": [m.name for m in t.metrics],
                         "default_split": t.default_split, "runnable": t.runnable} for t in TASKS.values()])
            return 0
        table = Table("task", "primary", "metrics", "default split", "status")
        table.columns[2].overflow = "fold"          # every metric name in full, folded over lines
        for t in TASKS.values():
            table.add_row(t.name, t.primary, ", ".join(m.name for m in t.metrics), t.default_split,
                          "runnable" if t.runnable else "declared (not runnable yet)")
    else:
        from bench.run.plugins import registries

        reg = registries()[args.what]
        if args.json:
            print_json([{"name": e.name, "description": e.description} for e in reg.entries()])
            return 0
        table = Table("name", "description")
        table.columns[0].no_wrap = True
        for e in reg.entries():
            table.add_row(e.name, e.description)
    new_console().print(table)
    return 0


def add_parsers(sub) -> None:
    ls = sub.add_parser("ls", help="list registered datasets, methods, metrics or tasks")
    ls.add_argument("what", choices=["datasets", "methods", "metrics", "tasks"])
    json_flag(ls)
    ls.set_defaults(fn=_cmd_ls)
