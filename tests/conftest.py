"""Shared fixtures: small factories and the shipped samples (never ../shared); and a check that the tests leave the
checkout as they found it (a test that writes into the committed tree, e.g. an analysis command run without
``--out``, fails the session). Models are not read from the shipped checkpoints (``BENCH_SHIPPED=off``) unless
a test asks for them."""

from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "datasets" / "samples"


def _tree_state() -> tuple[frozenset[str], str] | None:
    """The checkout's ``git status`` lines (untracked files included, ignored ones not) and a digest of the tracked
    changes' content; None outside a git checkout."""
    try:
        status = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=all"],
                                capture_output=True, text=True, timeout=120)
        diff = subprocess.run(["git", "-C", str(REPO), "diff", "HEAD", "--binary"], capture_output=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if status.returncode or diff.returncode:
        return None
    return frozenset(status.stdout.splitlines()), hashlib.sha256(diff.stdout).hexdigest()


def pytest_sessionstart(session: pytest.Session) -> None:
    session.config.stash[_TREE] = _tree_state()
    # a test trains what it fits unless it asks for the shipped checkpoints (tests/test_shipped_checkpoints.py)
    os.environ.setdefault("BENCH_SHIPPED", "off")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    before, after = session.config.stash.get(_TREE, None), _tree_state()
    if before is None or after is None or after == before:
        return
    changed = sorted(before[0] ^ after[0]) or ["(the content of a file already changed before the tests)"]
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line("error: the tests changed the checkout (they must write under tmp_path): "
                            + "; ".join(changed[:10]), red=True)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED


_TREE = pytest.StashKey[tuple[frozenset[str], str] | None]()


@pytest.fixture(scope="session")
def aistpp_episodes():
    from bench.datasets.aistpp import AISTPP

    return AISTPP(SAMPLES / "aistpp").episodes()


@pytest.fixture
def store(tmp_path):
    from bench.run.store import Store

    return Store(tmp_path / "store")


@pytest.fixture(scope="module")
def bench_cache(tmp_path_factory):
    """One feature/checkpoint cache (``$BENCH_CACHE``) per test module, so each module trains or tracks once and
    nothing leaks into the user's cache."""
    mp = pytest.MonkeyPatch()
    path = tmp_path_factory.mktemp("cache")
    mp.setenv("BENCH_CACHE", str(path))
    yield path
    mp.undo()
