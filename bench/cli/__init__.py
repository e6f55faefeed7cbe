"""The `bench` command: a thin front over the Python API.

    bench ls datasets|methods|metrics|tasks
    bench run METHOD DATASET [--task T] [--split S] [--seed N] [--limit K] [--preset full] [--pretrain-on D[:S]]
              [--stream measured|fixed:MS|scaled:K] [--store DIR] [--force]
    bench train METHOD DATASET [--split S] [--preset zoo] [--seed N] [--steps N] [--device cpu|cuda] [--out DIR]
    bench checkpoints list|pack|install [RECORD ... | PACK] [--store DIR] [--out FILE]
    bench suite NAME [--store DIR] [--force]
    bench grid (--suite NAME | --methods A,B --datasets X,Y [--seeds 0,1]) [--executor local|ray] [--workers N]
               [--address ADDR] [--keep-going] [--summary FILE] [--store DIR] [--force]
    bench rescore [RECORD ...] [--store DIR]
    bench compare A B [--check]        (two records or two stores)
    bench latency-check BENCH.json [--ratio 3] [--update]
    bench export mcap --run RECORD [--out FILE]
    bench export lerobot (DATASET | --run RECORD) --out DIR
    bench leaderboard [--store DIR] [--out DIR] [--print]
    bench regress [--store DIR] [--suite NAME] [--baseline FILE] [--update]
    bench data info NAME [--root DIR]
    bench data synth NAME --out DIR [--subjects N --reps N --seed N]
    bench data verify [NAME ...] [--root DIR] [--update]
    bench score coco-keypoints GT.json RESULTS.json [--json]
    bench sweep-sensors [--dataset aistpp] [--methods hold-last,ekf,ekf-ca] [--noise ...] [--drift ...] [--out DIR]
    bench deadline [RECORD ...] [--task keypoints2d|tracking|fusion] [--latencies 0,33,...] [--model measured] [--out DIR]
    bench early [RECORD ...] [--fractions 0.1,0.2,...] [--out DIR]
    bench spotting [RECORD ...] [--stride-ms 100] [--confirm 3] [--out DIR]

User errors print one line (``error: ...``) and exit 2. Heavy modules are imported inside the commands, so
``bench ls`` stays fast and imports no torch.
"""

from __future__ import annotations

import argparse
import sys

from bench.cli import common, compare, data, export, ls, report, run, score, sweep, train
from bench.core.errors import BenchError, did_you_mean
from bench.run.plugins import load_plugins

__all__ = ["main"]

# the command groups, in the order `bench --help` lists their commands
_GROUPS = (ls, run, train, compare, export, report, sweep, data, score)


class _Parser(argparse.ArgumentParser):
    """argparse with the project's one-line error: ``error: ...`` and exit 2 (``bench CMD --help`` for usage)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        print(f"error: {self.prog}: {message} (see `{self.prog} --help`)", file=sys.stderr)
        raise SystemExit(2)

    def _check_value(self, action, value):  # argparse's hook for choices: add "did you mean"
        if action.choices is not None and value not in action.choices:
            choices = ", ".join(map(str, action.choices))
            raise argparse.ArgumentError(action, f"invalid choice: {value!r}{did_you_mean(str(value), action.choices)} "
                                                 f"(choose from {choices})")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="bench", description="hri-bench: benchmark harness for perceiving people in HRI")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in _GROUPS:
        group.add_parsers(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        load_plugins()
        if hasattr(args, "store"):
            common.check_store_path(args.store)
        return args.fn(args)
    except BenchError as exc:
        message = " ".join(str(exc).split())        # one line, whatever the message holds
        if len(message) > 500:                      # never echo a whole bad input
            message = message[:480] + " ... (truncated)"
        print(f"error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted; the store keeps only complete records", file=sys.stderr)
        return 130
