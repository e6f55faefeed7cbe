"""HOTA equals TrackEval 1.3.0's on seeded random sequences (to 1e-12), per alpha and combined."""

from __future__ import annotations

import numpy as np
import pytest

trackeval = pytest.importorskip("trackeval")

from bench.metrics.hota import ALPHAS, combine_hota, hota  # noqa: E402
from bench.metrics.tracking import TrackFrame  # noqa: E402
from tests.metrics.test_tracking import contested_tracks, separated_tracks, to_frames, trackeval_data  # noqa: E402

CURVES = {"HOTA": "hota_curve", "DetA": "det_a", "AssA": "ass_a", "DetRe": "det_re", "DetPr": "det_pr",
          "AssRe": "ass_re", "AssPr": "ass_pr", "LocA": "loc_a", "OWTA": "owta_curve", "HOTA_TP": "tp",
          "HOTA_FN": "fn", "HOTA_FP": "fp"}


def _check(ours, ref) -> None:
    for theirs, mine in CURVES.items():
        np.testing.assert_allclose(getattr(ours, mine), np.asarray(ref[theirs], dtype=float), rtol=0, atol=1e-12,
                                   err_msg=theirs)
    summary = ours.summary()
    for k in ("HOTA(0)", "LocA(0)", "HOTALocA(0)"):
        assert summary[k] == pytest.approx(float(ref[k]), abs=1e-12), k


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize("kind", [contested_tracks, separated_tracks])
def test_hota_matches_trackeval(seed, kind):
    frames = to_frames(*kind(np.random.default_rng(seed)))
    _check(hota(frames), trackeval.metrics.HOTA({"PRINT_CONFIG": False}).eval_sequence(trackeval_data(frames)))


def test_combined_sequences_match_trackeval():
    metric = trackeval.metrics.HOTA({"PRINT_CONFIG": False})
    seqs = [to_frames(*contested_tracks(np.random.default_rng(100 + s))) for s in range(5)]
    ref = metric.combine_sequences({str(i): metric.eval_sequence(trackeval_data(f)) for i, f in enumerate(seqs)})
    _check(combine_hota([hota(f) for f in seqs]), ref)


def test_perfect_and_empty_tracking():
    frames = [TrackFrame(np.array([1, 2]), np.array([7, 8]), np.eye(2)) for _ in range(5)]
    s = hota(frames).summary()
    assert s["HOTA"] == pytest.approx(1.0) and s["AssA"] == pytest.approx(1.0) and s["LocA"] == pytest.approx(1.0)
    none = hota([TrackFrame(np.array([1]), np.zeros(0, int), np.zeros((1, 0)))] * 3)
    assert none.summary()["HOTA"] == 0.0 and (none.fn == 3).all() and len(ALPHAS) == 19
    swapped = frames[:3] + [TrackFrame(np.array([1, 2]), np.array([8, 7]), np.eye(2)) for _ in range(3)]
    # ids swap half-way: each match's pair shares 3 of its tracks' 6 frames each, A = 3 / (6 + 6 - 3)
    assert hota(swapped).summary()["AssA"] == pytest.approx(1 / 3) and hota(swapped).summary()["DetA"] == pytest.approx(1.0)
