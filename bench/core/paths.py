"""Where the checkout's own files are: the repository root and the folders the harness ships."""

from __future__ import annotations

from pathlib import Path

__all__ = ["REPO_ROOT", "LEADERBOARDS"]

REPO_ROOT = Path(__file__).resolve().parents[2]
LEADERBOARDS = REPO_ROOT / "leaderboards"
