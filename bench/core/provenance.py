"""Where a number came from: code version, libraries, machine, time."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from bench.core.paths import REPO_ROOT

__all__ = ["collect", "git_state", "cpu_model", "package_versions"]

_PACKAGES = ("hri-bench", "numpy", "pandas", "torch", "scipy", "opencv-python-headless", "mediapipe", "rich")
REPO = REPO_ROOT


def thread_count() -> int:
    """Threads the timed code may use: torch's setting when torch is loaded, else OMP_NUM_THREADS or the CPUs."""
    torch = sys.modules.get("torch")
    if torch is not None:
        return int(torch.get_num_threads())
    env = os.environ.get("OMP_NUM_THREADS")
    if env and env.isdigit():
        return int(env)
    return os.cpu_count() or 1


def git_state() -> tuple[str | None, bool | None]:
    """(HEAD sha, whether the tracked tree differs from it); (None, None) outside a git checkout."""
    try:
        sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return sha, bool(status.strip())


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def package_versions(names: tuple[str, ...]) -> dict[str, str]:
    """Installed version of each of ``names`` that is installed."""
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return versions


def collect(wall_time_s: float) -> dict[str, object]:
    sha, dirty = git_state()
    versions = package_versions(_PACKAGES)
    return {
        "git_sha": sha, "git_dirty": dirty, "packages": versions, "python": platform.python_version(),
        "torch": versions.get("torch"), "platform": platform.platform(), "cpu": cpu_model(),
        "cpu_count": os.cpu_count(), "threads": thread_count(),
        "date": datetime.now(timezone.utc).replace(microsecond=0).isoformat(), "wall_time_s": round(wall_time_s, 3),
        "argv": sys.argv[1:],
    }
