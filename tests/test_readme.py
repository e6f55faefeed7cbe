"""The README documents every command the CLI has, and names no command or make target that does not exist."""

import re

import pytest

from bench.cli import _parser
from tests.conftest import REPO

README = (REPO / "README.md").read_text()


def _subcommands(parser) -> dict[str, object]:
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return dict(action.choices)


def test_every_cli_command_is_in_the_commands_table_and_nothing_else_is():
    commands = set(_subcommands(_parser()))
    table = README.split("## Commands", 1)[1].split("\n## ", 1)[0]
    documented = set(re.findall(r"^\| `bench ([a-z][a-z-]*)", table, flags=re.M))
    assert documented == commands
    for name, sub in _subcommands(_parser()).items():      # `bench data info|synth`: each has its row
        if any(a.__class__.__name__ == "_SubParsersAction" for a in sub._actions):
            rows = set(re.findall(rf"^\| `bench {name} ([a-z][a-z-]*)", table, flags=re.M))
            assert rows == set(_subcommands(sub)), f"bench {name}: README rows {rows}"
    mentioned = set(re.findall(r"`(?:\.venv/bin/)?bench ([a-z][a-z-]*)", README))
    assert mentioned <= commands, f"README names commands the CLI lacks: {sorted(mentioned - commands)}"


def test_every_subcommand_option_in_the_table_exists():
    subs = _subcommands(_parser())
    table = README.split("## Commands", 1)[1].split("\n## ", 1)[0]
    for line in table.splitlines():
        m = re.match(r"^\| `bench ([a-z][a-z-]*)([^`]*)`", line)
        if not m:
            continue
        parser = subs[m.group(1)]
        nested = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
        if nested:                                           # `bench data synth ...`: that sub-command's options
            parser = nested[0].choices[m.group(2).split()[0]]
        known = {opt for a in parser._actions for opt in a.option_strings}
        flags = set(re.findall(r"(--[a-z][a-z-]*)", m.group(2)))
        assert flags <= known, f"bench {m.group(1)}: README lists {sorted(flags - known)}, not options of the CLI"


def test_make_targets_named_in_the_readme_exist():
    makefile = (REPO / "Makefile").read_text()
    targets = set(re.findall(r"^([a-z][a-z-]*):", makefile, flags=re.M))
    named = set(re.findall(r"`make ([a-z][a-z-]*)", README)) | set(re.findall(r"^make ([a-z][a-z-]*)", README, re.M))
    assert {"demo", "test"} <= named and named <= targets, sorted(named - targets)


def test_readme_tolerance_table_matches_the_methods_numerics():
    """The 'Reproducible on any machine' table names every registered method once, in the row of its
    ``exact_numerics``."""
    from bench.methods.registry import methods as baselines

    text = README
    lines = [line.strip() for line in text.splitlines()]
    rows = [line for line in lines if line.startswith("| float64, no iterative optimiser")
            or line.startswith("| trained by an iterative optimiser")]
    assert len(rows) == 2
    named: dict[str, bool] = {}
    for row in rows:
        exact = row.startswith("| float64")
        for token in row.rsplit("|", 2)[-2].split(","):
            token = token.strip()
            matches = [m for m in baselines if m == token or (token.endswith("*") and m.startswith(token[:-1]))]
            assert matches, f"{token!r} names no registered method"
            for m in matches:
                named[m] = exact
    assert set(named) == set(baselines), f"missing from the table: {sorted(set(baselines) - set(named))}"
    for m, exact in named.items():
        assert baselines.get(m).exact_numerics is exact, f"{m}: the table says exact_numerics={exact}"
    assert re.search(r"1e-9 x max\(1", text)


# a negative number is written with the minus sign U+2212 (a hyphen before a number is a range's dash)
_ANNOTATED = re.compile(r"(\u2212?\d+(?:\.\d+)?)<!--([rpta]) ([^>]*?)-->")


def _analysis_value(name: str, path: str) -> float:
    """``leaderboards/analysis/NAME.json`` at ``path``: dotted keys, list items picked by ``[field=value,...]``
    (every pick must match exactly one item), and an optional ``*SCALE`` (e.g. metres to centimetres)."""
    import json

    path, _, scale = path.partition("*")
    node: object = json.loads((REPO / "leaderboards" / "analysis" / f"{name}.json").read_text())
    for part in re.findall(r"[^.\[\]]+|\[[^\]]*\]", path):
        if part.startswith("["):
            want = dict(kv.split("=", 1) for kv in part[1:-1].split(","))
            hits = [x for x in node if all(str(x.get(k)) == v for k, v in want.items())]
            assert len(hits) == 1, f"{name}.json {path}: {part} picks {len(hits)} items"
            node = hits[0]
        else:
            node = node[int(part)] if isinstance(node, list) else node[part]
    assert isinstance(node, (int, float)), f"{name}.json {path}: {node!r} is not a number"
    return float(node) * (float(scale) if scale else 1.0)


def _checked_blocks(text: str) -> list[str]:
    return re.findall(r"<!-- checked-numbers -->(.*?)<!-- /checked-numbers -->", text, flags=re.S)


def test_readme_numbers_match_their_records():
    """Inside the README's checked blocks every number with a decimal point names its source in a comment
    beside it: ``<!--r STEM METRIC[:value|ci_low|ci_high|n]-->`` (a run record of the committed store, compared
    at the digits shown), ``<!--t TABLE ROW METRIC[:value|sd_over_seeds|ci_low|ci_high|n|rank]-->`` (a row of a
    generated leaderboard table, ``leaderboards/TABLE.csv``: the mean over its seeds; ROW is the method, then
    ``+PRESET`` and ``<PRETRAIN`` where it has them), ``<!--a NAME PATH-->`` (an analysis output,
    ``leaderboards/analysis/NAME.json``, see :func:`_analysis_value`) or ``<!--p WHERE-->`` (a paper's own
    number); a negative one starts with U+2212, the minus sign."""
    from bench.report.claims import CLAIMS
    from bench.run.store import Store

    store = Store(REPO / "leaderboards" / "results")
    blocks = _checked_blocks(README)
    assert blocks, "the README has no checked-numbers block"
    checked = 0
    for block in blocks:
        bare = _ANNOTATED.sub("", block)
        loose = re.findall(r"(?<![\w@.\[-])\d+\.\d+(?![\w\]])", bare)
        assert not loose, f"numbers without a source in a checked block: {loose}"
        for shown, kind, ref in _ANNOTATED.findall(block):
            shown = shown.replace("\u2212", "-")
            if kind == "p":       # a paper's number: one of the claims bench/report/claims.py transcribes
                digits = len(shown.split(".")[1]) if "." in shown else 0
                assert any(f"{c.value:.{digits}f}" == shown for c in CLAIMS), f"{shown} ({ref}) is no paper claim"
                continue
            if kind == "t":       # a leaderboard row over its seeds, as bench leaderboard wrote it
                table, row, metric = ref.split()
                metric, _, field = metric.partition(":")
                value = _table_value(table, row, metric, field or "value")
                if field == "rank":
                    assert value.rstrip("=") == shown, f"README says rank {shown}, {table} {row} is {value}"
                else:
                    digits = len(shown.split(".")[1]) if "." in shown else 0
                    assert f"{float(value):.{digits}f}" == shown, \
                        f"README says {shown}, {table} {row} {metric} {field} is {value}"
                checked += 1
                continue
            if kind == "a":       # an analysis output (bench sweep-sensors, bench deadline) as the code wrote it
                name, path = ref.split()
                value = _analysis_value(name, path)
                digits = len(shown.split(".")[1]) if "." in shown else 0
                assert f"{value:.{digits}f}" == shown, f"README says {shown}, analysis/{name}.json {path} is {value}"
                checked += 1
                continue
            stem, metric = ref.split()
            metric, _, field = metric.partition(":")
            rec = store.get(stem)
            assert rec is not None, f"{shown}: no record {stem}"
            value = getattr(rec.metric(metric), field or "value")
            digits = len(shown.split(".")[1]) if "." in shown else 0
            assert f"{value:.{digits}f}" == shown, f"README says {shown}, {stem} {metric} {field} is {value}"
            checked += 1
    assert checked >= 10


def _table_value(table: str, row: str, metric: str, field: str) -> str:
    import csv

    method, _, pretrain = row.partition("<")
    method, _, preset = method.partition("+")
    with open(REPO / "leaderboards" / f"{table}.csv", newline="") as f:
        for r in csv.DictReader(f):
            if (r["method"], r["preset"], r["pretrain"], r["metric"]) == (method, preset, pretrain, metric):
                return r[field]
    raise AssertionError(f"leaderboards/{table}.csv has no row {row} with {metric}")


def test_readme_counts_the_hostile_input_cases():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-p", "no:cacheprovider",
                          str(REPO / "tests" / "test_hostile_inputs.py")], capture_output=True, text=True, cwd=REPO)
    n = sum(1 for line in out.stdout.splitlines() if "::" in line)
    assert f"`tests/test_hostile_inputs.py`: {n} cases" in README


def _subparsers():
    """{"run": parser, "data info": parser, ...}: every subcommand of the CLI."""
    import argparse

    out = {}

    def walk(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, f"{prefix} {name}".strip())
                return
        out[prefix] = parser

    walk(_parser(), "")
    return out


def test_the_command_table_names_every_option_of_each_help_and_nothing_else():
    """The README's command table and `bench CMD --help` agree: the options of a command (all its rows together,
    e.g. the three `export` formats) are exactly the ones its parser has."""
    text = (REPO / "README.md").read_text()
    rows = re.findall(r"^\| `bench ([^`]+)` \|", text, re.M)
    parsers = _subparsers()
    documented: dict[str, set[str]] = {}
    for row in rows:
        words = row.replace("\\|", "|").split()
        name = next((f"{words[0]} {words[1]}" for _ in [0] if len(words) > 1 and f"{words[0]} {words[1]}" in parsers),
                    words[0])
        assert name in parsers, f"README row `bench {row}` names no command"
        documented.setdefault(name, set()).update(re.findall(r"--[a-z][a-z-]*", row))
    for name, parser in parsers.items():
        assert name in documented, f"`bench {name}` is missing from the README's command table"
        options = {o for a in parser._actions for o in a.option_strings if o.startswith("--") and o != "--help"}
        options -= {"--data-root"} if name == "data info" else set()        # --root's alias
        assert documented[name] == options, (f"`bench {name}`: README {sorted(documented[name] - options)} not in "
                                             f"--help; --help {sorted(options - documented[name])} not in README")


# README commands the quick walk does not run (each is parsed, and each is run elsewhere), and why
_NOT_RUN = {
    "run dlsam-m4 ": "trains for minutes (the pre-training test runs the same path on a small config)",
    "run mc-hrnet-am ": "trains for minutes (or, --preset zoo, predicts the 10 test videos)",
    "train mc-hrnet-am ": "trains for most of an hour (tests/test_zoo.py trains, resumes and loads small runs)",
    "data verify": "regenerates every simulated set (tests/sim/test_revisions.py does)",
    "suite smoke": "minutes; CI runs it (.ci/run)",
    "grid --suite smoke --executor ray": "needs a Ray cluster at HEAD; tests/test_ray_cluster.py starts one",
    "compare leaderboards/results /tmp/new": "needs the smoke suite's store; CI runs it",
    "rescore --store /tmp/copy": "re-scores all 68 records (minutes); tests/test_grid.py covers rescore",
    "export lerobot": "needs the separate LeRobot environment (make lerobot-test)",
    "grid --suite full": "the whole suite (tens of minutes); tests/test_checkpoints.py runs the same path on two cells",
    "checkpoints pack --store /tmp/full": "needs the full suite's store; tests/test_checkpoints.py packs a grid's",
    "checkpoints install /tmp/full.tar": "needs that pack; tests/test_checkpoints.py installs one into an empty cache",
    "compare leaderboards/results /tmp/full": "needs the full suite's store; tests/test_shipped_checkpoints.py checks a "
                                              "cell run from the shipped checkpoints against its committed record",
}
# bare, these rebuild a whole committed analysis over the store (minutes); their quick forms in the README run
_NOT_RUN_EXACT = {
    "deadline": "streams every keypoints2d record of the store (tests/tasks/test_streaming.py covers each path)",
    "sweep-sensors": "re-simulates the full sensor grid (tests/test_sweep_sensors.py runs a small one)",
}
_REWRITES_COMMITTED = {"sweep-sensors", "deadline", "early"}   # run as written it rewrites leaderboards/analysis: run into a scratch --out
_WRITES = ("run", "suite", "grid", "rescore", "sweep-sensors", "deadline", "early", "export", "data synth", "train")


def _readme_commands() -> list[tuple[str, str]]:
    """``(command, comment)`` of every `bench` line in the README's code (fenced blocks and indented lines)."""
    import re

    out = []
    for line in README.splitlines():
        m = re.search(r"(?:^|&& )\.venv(?:-lerobot)?/bin/bench (.+)$", line.strip())
        if m:
            command, _, comment = m.group(1).partition("#")
            out.append((command.strip(), comment.strip()))
    return out


def test_every_readme_command_parses_and_every_writing_one_says_where_it_writes():
    import shlex

    commands = _readme_commands()
    assert len(commands) >= 10
    parser = _parser()
    for command, comment in commands:
        args = shlex.split(command)
        parser.parse_args(args)                                   # exits (a failure) on an unknown option
        writes = args[0] in _WRITES and not (args[0] == "leaderboard" and "--print" in args)
        if writes and not {"--store", "--out"} & set(args):
            assert "leaderboards/analysis" in comment or "writes" in comment, \
                f"`bench {command}` writes but names neither --store nor --out nor where it writes"


def test_the_quick_readme_commands_run_as_written(tmp_path):
    """Every README command that takes seconds runs and exits 0, with its store and output folders moved into a
    scratch folder (so the committed store is never written)."""
    import os
    import shlex
    import signal
    import subprocess
    import sys

    ran = 0
    for command, _ in _readme_commands():
        if any(command.startswith(s) for s in _NOT_RUN) or command in _NOT_RUN_EXACT:
            continue
        args = [a.replace("/tmp/", f"{tmp_path}/") for a in shlex.split(command)]
        if command in _REWRITES_COMMITTED:
            args += ["--out", str(tmp_path / "analysis")]
        # its own process group, so a command that times out is stopped with every worker it started
        proc = subprocess.Popen([sys.executable, "-m", "bench.cli", *args], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, cwd=REPO, env={**os.environ, "COLUMNS": "120"},
                                start_new_session=True)
        try:
            _, err = proc.communicate(timeout=600)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise AssertionError(f"`bench {command}` ran past 600 s (stopped with its process group)") from None
        assert proc.returncode == 0, (command, err[-2000:])
        ran += 1
    assert ran >= 6


def test_the_performance_section_is_generated_from_the_committed_benchmark_run():
    """The README's Performance section is `python -m bench.report.performance`'s rendering of the committed
    `leaderboards/performance.json` (a `make bench` run of committed code), and that run states the figures
    the project holds itself to, each with its goal or as a plain measurement."""
    from bench.report.performance import DEFAULT_PERFORMANCE, load, render

    data = load(DEFAULT_PERFORMANCE)
    assert render(data) in README, "README Performance is stale: run `python -m bench.report.performance`"
    assert data["git_commit"] and data["git_dirty"] is False, "the run must be of committed code"
    figures = data["figures"]
    for key in ("scoring.coco_vs_pycocotools", "scoring.coco_vs_faster_coco_eval",
                "scoring.coco_command_vs_pycocotools", "readers.cad60_ratio", "readers.kard_ratio",
                "fusion.step.ekf", "fusion.step.ekf-ca", "fusion.step.dlsam-m4", "fusion.ratio.ekf",
                "action.step.skeleton-cnn", "dtw.knn_per_sequence", "harness.leaderboard_per_100_records",
                "vision.mc-hrnet-am", "video.dense_traj_online"):
        assert key in figures, f"{key} missing from the committed benchmark run"
    for key in ("scoring.coco_growth", "readers.cad60_growth", "readers.kard_growth", "dtw.growth"):
        assert key in data["tables"], f"growth table {key} missing from the committed benchmark run"
    for key, fig in figures.items():       # what a floor asserts held in the run that was committed
        floor = fig.get("floor")
        if floor is not None:
            assert fig["value"] >= floor if fig["better"] == "higher" else fig["value"] <= floor, key


def test_the_performance_renderer_says_goals_met_and_missed():
    from bench.report.performance import render

    run = {"machine": {"cpu": "CPU", "cpu_count": 2, "python": "3.11"}, "git_commit": "abcdef0123", "git_dirty": False,
           "finished_at": "2026-01-01T00:00:00+00:00", "tables": {
               "g": {"what": "w", "size": "images", "sizes": [10, 100], "seconds": [0.001, 0.01], "growth": "linear",
                     "exponent": 1.0, "section": "scoring"}},
           "figures": {
               "a": {"what": "fast", "value": 12.34, "unit": "x", "better": "higher", "goal": 10, "floor": 5,
                     "reference": "ref", "section": "scoring"},
               "b": {"what": "slow", "value": 0.25, "unit": "ms", "better": "lower", "goal": 0.1, "floor": None,
                     "reference": None, "section": "fusion"}}}
    text = render(run)
    assert "| fast | 12.3x | ref | ≥ 10.0x | yes | 5.00x |" in text
    assert "| slow | 0.250 ms |  | ≤ 0.100 ms | **no** |  |" in text
    assert "| images | 10 | 100 |" in text and "| ms | 1.00 | 10.0 |" in text and "exponent 1.00" in text


def test_make_bench_parts_merge_into_one_run_or_are_refused(tmp_path):
    import json

    from bench.core.errors import ConfigError
    from bench.report.performance import load, main, merge

    def part(name, fig, commit="abc", finished="2026-01-01T00:00:00+00:00"):
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({"schema_version": 1, "command": f"python -m pytest {name}", "git_commit": commit,
                                    "git_dirty": False, "finished_at": finished,
                                    "machine": {"cpu": "CPU", "cpu_count": 2, "python": "3.11"}, "tables": {},
                                    "figures": {fig: {"what": fig, "value": 1.0, "unit": "x", "better": "higher",
                                                      "goal": None, "floor": None, "section": "other"}}}))
        return path

    a, b = part("a", "f1"), part("b", "f2", finished="2026-01-02T00:00:00+00:00")
    run = merge([a, b])
    assert set(run["figures"]) == {"f1", "f2"} and run["finished_at"] == "2026-01-02T00:00:00+00:00"
    with pytest.raises(ConfigError, match="git_commit differs"):
        merge([a, part("c", "f3", commit="other")])
    with pytest.raises(ConfigError, match="'f1' is stated by another part too"):
        merge([a, part("d", "f1")])
    readme = tmp_path / "README.md"
    readme.write_text("x\n<!-- performance -->\n<!-- /performance -->\ny\n")
    out = tmp_path / "performance.json"
    assert main([str(out), "--readme", str(readme), "--merge", str(a), str(b)]) == 0
    assert set(load(out)["figures"]) == {"f1", "f2"} and "| f2 | 1.00x |" in readme.read_text()
    assert main([str(out), "--readme", str(readme), "--check"]) == 0
