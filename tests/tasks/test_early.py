"""Early recognition (bench early, bench.report.early): action labels from the first part of each sequence,
checked against answers derived here."""

from __future__ import annotations

import json
from dataclasses import replace
from math import ceil

import numpy as np
import pytest

from bench.report.early import early_curve
from bench.run.store import DEFAULT_STORE, Store

STORE = Store(DEFAULT_STORE)


def _path(stem: str):
    return DEFAULT_STORE / "records" / f"{stem}.json"


def test_knn_dtw_on_half_sequences_is_the_classifier_on_their_first_half():
    """At 100 % the committed cell's own accuracy (re-running reproduces it); at 50 % the same classifier, fitted
    here on the training side, labels each test sequence cut by hand to its first ceil(T / 2) frames."""
    from bench.datasets.registry import datasets
    from bench.methods.action_refs import KnnDTW, KnnDTWConfig

    stem = "action__service-sim__random-75-25__knn-dtw__seed0"
    rec = STORE.get(stem)
    c = early_curve(_path(stem), STORE, (0.5, 1.0))
    assert c.values["accuracy"][1] == pytest.approx(rec.metric("accuracy").value, abs=1e-12) == c.offline
    train, test = datasets.get("service-sim")().split("random-75-25")
    m = KnnDTW(KnnDTWConfig(**rec.config), seed=0)
    m.fit(train, "action")
    half = [replace(ep, joints3d=ep.joints3d[:ceil(ep.num_frames / 2)]) for ep in test]
    preds = m.predict(half)
    by_hand = np.mean([p.label == ep.labels["action"] for p, ep in zip(preds, test)])
    assert c.values["accuracy"][0] == pytest.approx(by_hand, abs=1e-12)
    assert c.mean_frames[0] == pytest.approx(np.mean([h.num_frames for h in half]))
    assert c.floor == "majority" and c.floor_value == STORE.get(
        "action__service-sim__random-75-25__majority__seed0").metric("accuracy").value


def test_the_majority_floor_is_flat_and_bench_early_writes_its_curve(tmp_path, capsys):
    from bench.cli import main

    stem = "action__service-sim__random-75-25__majority__seed0"
    assert main(["early", str(_path(stem)), "--fractions", "0.1,0.5,1", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "early_action.json").read_text())
    (c,) = doc["curves"]
    assert c["values"]["accuracy"] == [STORE.get(stem).metric("accuracy").value] * 3     # it ignores its input
    assert c["reaches_offline_at"] == 0.1 and doc["provenance"]["git_sha"]
    assert (tmp_path / "early__action__service-sim__random-75-25.png").stat().st_size > 1000
    assert "against the share of each sequence observed" in capsys.readouterr().out


def test_bench_early_refuses_other_tasks_and_bad_fractions_in_one_line(capsys):
    from bench.cli import main

    for argv, said in ((["early", str(_path("fusion__aistpp__all__ekf__seed0"))], "not fusion"),
                       (["early", str(_path("action__service-sim__random-75-25__majority__seed0")), "--fractions",
                         "0,1"], "in (0, 1]")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and said in err and err.count("\n") == 1
