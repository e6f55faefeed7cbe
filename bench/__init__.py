"""hri-bench: a benchmark harness for perceiving people in human-robot interaction.

The Python API mirrors the CLI: ``bench.datasets.load``, ``bench.run.runner.run_cell``, ``bench.run.store.Store``,
``bench.report.leaderboard.build``. Importing ``bench`` imports no heavy dependency (torch, OpenCV, MediaPipe, Ray).
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
