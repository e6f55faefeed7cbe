"""Simulated sets are the same bytes on every machine: the manifest's revisions, at this CPU's dispatch and at a
lowered one (numpy without its dispatched SIMD features, torch at ``default``, OpenCV without AVX)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from bench.sim.manifest import MANIFEST, Check, expected_revisions, verify
from bench.sim.synth import SIM_DATASETS
from bench.core.dispatch import lowered_dispatch_env

_CHILD = """
import json, sys
from bench.sim.manifest import verify
from bench.core.dispatch import dispatch_summary
import torch  # noqa: F401  (so the summary shows torch's capability in this process)
checks = verify()
print(json.dumps({"dispatch": dispatch_summary(), "revisions": {c.name: c.revision for c in checks}}))
"""


def test_manifest_lists_every_registered_simulated_set():
    assert set(expected_revisions()) == set(SIM_DATASETS)
    doc = json.loads(MANIFEST.read_text())
    for name, (source, params) in SIM_DATASETS.items():
        assert doc["sets"][name]["simulator"] == source and doc["sets"][name]["params"] == params


def test_every_simulated_set_has_the_manifest_revision_here_and_under_lowered_dispatch(tmp_path, monkeypatch):
    """Regenerates every registered set twice, in this process and in a child with lowered dispatch (both at
    once, on fresh caches): both must give the committed revisions."""
    child_env = lowered_dispatch_env()
    child_env["BENCH_CACHE"] = str(tmp_path / "lowered")
    child = subprocess.Popen([sys.executable, "-c", _CHILD], env=child_env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    monkeypatch.setenv("BENCH_CACHE", str(tmp_path / "here"))
    here = {c.name: c.revision for c in verify()}
    out, err = child.communicate(timeout=900)
    assert child.returncode == 0, err[-3000:]
    lowered = json.loads(out.strip().splitlines()[-1])
    # the child really ran lowered: no numpy feature above the baseline, torch at its default kernels
    assert lowered["dispatch"]["numpy_dispatch"] == [] and lowered["dispatch"]["torch_capability"] == "DEFAULT"
    want = expected_revisions()
    assert here == want, "regenerated here at other revisions than datasets/synthetic/revisions.json"
    assert lowered["revisions"] == want, "lowered dispatch changed a simulated set's bytes"


def test_verify_reports_a_folder_that_differs(tmp_path):
    from bench.sim.synth import synth

    root = synth("dlsam", tmp_path / "d", subjects=2, reps=1, seed=1)   # another seed: other bytes
    (check,) = verify(["dlsam-sim"], root=root)
    assert isinstance(check, Check) and not check.ok and check.expected == expected_revisions()["dlsam-sim"]


def test_verify_cli_errors(capsys):
    from bench.cli import main

    assert main(["data", "verify", "no-such-sim"]) == 2
    assert "not a registered simulated set: no-such-sim" in capsys.readouterr().err
    assert main(["data", "verify", "kard-sim", "dlsam-sim", "--root", "x"]) == 2
    assert "give exactly one set name" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["dlsam-sim"])
def test_verify_cli_passes_on_the_cached_copy(name, capsys, bench_cache):
    from bench.cli import main

    assert main(["data", "verify", name]) == 0
    assert "matches the manifest" in capsys.readouterr().out
