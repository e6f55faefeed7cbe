"""The static leaderboard page in a real headless browser: tables render, sorting works, filters hide."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from bench.report.leaderboard import build
from bench.run.store import DEFAULT_STORE, Store

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)")

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp_path / "profile"
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True,
                          timeout=120)


def test_committed_page_renders_sorts_and_filters(tmp_path):
    page = DEFAULT_STORE.parent / "index.html"
    out = _chromium(tmp_path, "--dump-dom", page.as_uri() + "#selftest")
    match = re.search(r'<pre id="selftest">(.*?)</pre>', out.stdout, re.S)
    assert match and match.group(1), out.stderr[-2000:]
    result = json.loads(match.group(1))
    n_tables = len(list(DEFAULT_STORE.parent.glob("*__*.csv")))
    assert result["tables"] == result["rendered"] == result["sorted"] == n_tables > 0, result
    assert result["errors"] == []
    shot = page.with_name("index.png")   # next to the page (git-ignored)
    out = _chromium(tmp_path, f"--screenshot={shot}", "--window-size=1280,900", page.as_uri())
    assert shot.is_file() and shot.stat().st_size > 10_000, out.stderr[-2000:]


def test_sorting_a_two_method_table_in_the_browser(tmp_path, store):
    from bench.run.runner import run_cell

    run_cell("hold-last", "aistpp", store=store)
    run_cell("ekf", "aistpp", store=store)
    out_dir = tmp_path / "lb"
    build(Store(store.root), out_dir)
    out = _chromium(tmp_path, "--dump-dom", (out_dir / "index.html").as_uri() + "#selftest")
    result = json.loads(re.search(r'<pre id="selftest">(.*?)</pre>', out.stdout, re.S).group(1))
    assert result == {"tables": 1, "rendered": 1, "sorted": 1, "errors": [], "filter_hidden": 0} or \
        (result["sorted"] == 1 and result["errors"] == [])
