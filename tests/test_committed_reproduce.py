"""The committed store is what the code computes now: a few cheap cells run again and checked against their
committed records with `bench compare --check`'s tolerances (a change that moves a method's inputs or outputs
without changing its cell key fails here, not on a user's machine)."""

from bench.core.paths import LEADERBOARDS
from bench.report.compare import check_paths
from bench.run.runner import run_cell
from bench.run.store import Store

# no training, a few seconds each: the Kinect-model inputs of the joint-angles task on two sets, and DTW
CELLS = (("angles-raw", "kard-sim"), ("angles-raw", "gestures-sim"), ("knn-dtw", "cad60-sim"))


def test_cheap_committed_cells_reproduce(tmp_path):
    store = Store(tmp_path / "store")
    for method, dataset in CELLS:
        run_cell(method, dataset, store=store)
    checks = check_paths(LEADERBOARDS / "results", store.root)
    assert len(checks) == len(CELLS)
    assert all(c.ok for c in checks), [c for c in checks if not c.ok]
