"""The README documents every command the CLI has, and names no command or make target that does not exist."""

import re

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


_ANNOTATED = re.compile(r"(\d+(?:\.\d+)?)<!--([rp]) ([^>]*?)-->")


def _checked_blocks(text: str) -> list[str]:
    return re.findall(r"<!-- checked-numbers -->(.*?)<!-- /checked-numbers -->", text, flags=re.S)


def test_readme_numbers_match_their_records():
    """Inside the README's checked blocks every number with a decimal point names its source in a comment
    beside it: ``<!--r STEM METRIC[:value|ci_low|ci_high|n]-->`` (a run record of the committed store, compared
    at the digits shown) or ``<!--p WHERE-->`` (a paper's own number)."""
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
            if kind == "p":       # a paper's number: one of the claims bench/report/claims.py transcribes
                digits = len(shown.split(".")[1]) if "." in shown else 0
                assert any(f"{c.value:.{digits}f}" == shown for c in CLAIMS), f"{shown} ({ref}) is no paper claim"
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


def test_readme_counts_the_hostile_input_cases():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-p", "no:cacheprovider",
                          str(REPO / "tests" / "test_hostile_inputs.py")], capture_output=True, text=True, cwd=REPO)
    n = sum(1 for line in out.stdout.splitlines() if "::" in line)
    assert f"`tests/test_hostile_inputs.py`: {n} cases" in README
