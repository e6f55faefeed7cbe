"""`bench ls`: the registered datasets, methods, metrics and tasks, and the baselines with their zoo checkpoints."""

from __future__ import annotations

from bench.cli.common import json_flag, new_console, print_json


def _cmd_ls(args) -> int:
    from rich.table import Table

    if args.what == "baselines":
        return _baselines(args)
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


def _baselines(args) -> int:
    """Every method with its tasks, presets and whether it trains; the zoo checkpoints of those that have one."""
    from rich.table import Table

    from bench.methods.base import Method
    from bench.run.plugins import registries
    from bench.run.runner import presets
    from bench.run.zoo import entries

    cards = entries()
    rows = []
    reg = registries()["methods"]
    for e in reg.entries():
        cls = reg.get(e.name)
        zoo = [c for c in cards if c["method"] == cls.name]
        rows.append({"method": cls.name, "tasks": list(cls.tasks), "presets": presets(cls),
                     "trains": cls.training is not Method.training,
                     "zoo": [{"dataset": c["dataset"], "split": c["split"], "seed": c["seed"], "steps": c["steps"],
                              "sha256": c["sha256"]} for c in zoo]})
    if args.json:
        print_json(rows)
        return 0
    table = Table("method", "tasks", "presets", "bench train", "zoo checkpoints", title="baselines")
    table.columns[0].no_wrap = True
    for r in rows:
        zoo = "; ".join(f"{z['dataset']} seed {z['seed']} ({z['steps']} steps)" for z in r["zoo"]) or "–"
        table.add_row(r["method"], ", ".join(r["tasks"]), ", ".join(r["presets"]) or "–",
                      "yes" if r["trains"] else "–", zoo)
    new_console().print(table)
    return 0


def add_parsers(sub) -> None:
    ls = sub.add_parser("ls", help="list registered datasets, methods, metrics or tasks, or the baselines with "
                                   "their zoo checkpoints")
    ls.add_argument("what", choices=["datasets", "methods", "metrics", "tasks", "baselines"])
    json_flag(ls)
    ls.set_defaults(fn=_cmd_ls)
