"""Tracking metrics: toy cases counted by hand, agreement with TrackEval / py-motmetrics / a poseval-style
reference built on motmetrics' MOTAccumulator, DTW against a pure-Python DP, and bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bench.core.errors import MetricError
from bench.metrics.curves import (
    action_tracking_accuracy, dtw_distance, dtw_path, normalised_dtw, pose_curve_deviation, pose_curve_fit_rate,
)
from bench.geometry.boxes import box_iou_xywh
from bench.metrics.tracking import (
    PoseFrame, TrackFrame, clear_mot, combine_clear, combine_identity, head_size_xywh,
    identity_scores, pose_tracking_mota,
)

mm = pytest.importorskip("motmetrics")
trackeval = pytest.importorskip("trackeval")

SAMPLE = Path(__file__).resolve().parents[2] / "datasets" / "samples" / "posetrack18" / "annotations"


def frame(gt, tr, sim) -> TrackFrame:
    return TrackFrame(np.array(gt, dtype=np.int64), np.array(tr, dtype=np.int64),
                      np.array(sim, dtype=float).reshape(len(gt), len(tr)))


# --- toy scenarios (TrackEval tests/test_metrics.py style) ---------------------------------------------------

def test_perfect_tracking():
    seq = [frame([1, 2], [7, 8], [[0.9, 0.0], [0.0, 0.9]]) for _ in range(3)]
    c, i = clear_mot(seq), identity_scores(seq)
    assert (c.tp, c.fn, c.fp, c.idsw, c.frag, c.mt, c.pt, c.ml) == (6, 0, 0, 0, 0, 2, 0, 0)
    assert c.mota == 1.0 and c.motp == pytest.approx(0.9)
    assert (i.idtp, i.idfn, i.idfp, i.idf1) == (6, 0, 0, 1.0)


def test_identity_switch():
    # GT 1 is followed by tracker 10 for two frames, then by tracker 11
    seq = [frame([1], [10], [[0.8]])] * 2 + [frame([1], [11], [[0.8]])] * 2
    c, i = clear_mot(seq), identity_scores(seq)
    assert (c.tp, c.fn, c.fp, c.idsw, c.frag) == (4, 0, 0, 1, 0)
    assert c.mota == pytest.approx((4 - 0 - 1) / 4)
    assert (i.idtp, i.idfn, i.idfp) == (2, 2, 2) and i.idf1 == pytest.approx(0.5)


def test_miss_false_positive_and_fragmentation():
    # frame 2: the tracker box drifts below IoU 0.5 -> one miss and one FP; frame 3 the same tracker is back
    seq = [frame([1], [10], [[0.9]]), frame([1], [10], [[0.9]]), frame([1], [10], [[0.3]]),
           frame([1], [10], [[0.9]]), frame([], [20], np.zeros((0, 1)))]
    c = clear_mot(seq)
    assert (c.tp, c.fn, c.fp, c.idsw, c.frag, c.mt, c.pt, c.ml) == (3, 1, 2, 0, 1, 0, 1, 0)
    assert c.mota == pytest.approx((3 - 2 - 0) / 4) and c.moda == pytest.approx(0.25)
    assert c.recall == pytest.approx(0.75) and c.precision == pytest.approx(3 / 5)


def test_frame_without_tracker_detections_keeps_previous_state():
    # TrackEval quirk kept on purpose: a frame with no tracker detections does not end the track, so no Frag
    seq = [frame([1], [10], [[0.9]]), frame([1], [], np.zeros((1, 0))), frame([1], [10], [[0.9]])]
    c = clear_mot(seq)
    assert (c.tp, c.fn, c.frag, c.idsw) == (2, 1, 0, 0)


def test_continuation_beats_higher_similarity_and_switch_counts_against_last_match():
    seq = [frame([1], [10], [[0.9]]),
           frame([1], [10, 11], [[0.6, 0.95]]),   # keeps 10 although 11 fits better
           frame([1], [11], [[0.9]])]             # now 11: a switch
    c = clear_mot(seq)
    assert (c.tp, c.fp, c.idsw) == (3, 1, 1)
    assert c.motp == pytest.approx((0.9 + 0.6 + 0.9) / 3)


def test_tuples_accepted_and_combine_sums_counts():
    a = [([1], [5], [[0.7]]), ([1], [6], [[0.7]])]
    b = [([2], [], np.zeros((1, 0)))]
    ca, cb = clear_mot(a), clear_mot(b)
    comb = combine_clear([ca, cb])
    assert (comb.tp, comb.fn, comb.idsw) == (2, 1, 1) and comb.mota == pytest.approx((2 - 1) / 3)
    ci = combine_identity([identity_scores(a), identity_scores(b)])
    assert (ci.idtp, ci.idfn, ci.idfp) == (1, 2, 1)


# --- random track sets ------------------------------------------------------------------------------------

def contested_tracks(rng: np.random.Generator):
    """Overlapping boxes, swapping ids, misses and FPs: every kind of ambiguity the matching must resolve."""
    n_t, n_p = int(rng.integers(5, 25)), int(rng.integers(1, 6))
    pos = rng.uniform(0, 150, (n_p, 2))
    ids = np.arange(n_p) + 100
    gi, ti, gb, tb = [], [], [], []
    for _ in range(n_t):
        pos += rng.normal(0, 8, pos.shape)
        present = rng.random(n_p) < 0.8
        g = np.flatnonzero(present)
        boxes = np.c_[pos[g], np.full((len(g), 2), 50.0)]
        if rng.random() < 0.2 and n_p > 1:
            a, b = rng.choice(n_p, 2, replace=False)
            ids[[a, b]] = ids[[b, a]]
        det = rng.random(len(g)) < 0.8
        t_ids = ids[g[det]]
        t_boxes = boxes[det] + rng.normal(0, 6, (int(det.sum()), 4)) * [1, 1, 0.5, 0.5]
        n_fp = int(rng.integers(0, 3))
        fp_ids = rng.choice(np.arange(50, 60), n_fp, replace=False)
        t_ids = np.r_[t_ids, fp_ids]
        t_boxes = np.r_[t_boxes, np.c_[rng.uniform(0, 150, (n_fp, 2)), np.full((n_fp, 2), 50.0)]]
        perm = rng.permutation(len(t_ids))
        gi.append(g.astype(np.int64))
        gb.append(boxes)
        ti.append(t_ids[perm].astype(np.int64))
        tb.append(t_boxes[perm])
    return gi, ti, gb, tb


def separated_tracks(rng: np.random.Generator):
    """Persons far apart, FPs elsewhere: each box has at most one candidate, so any matching rule agrees."""
    n_t, n_p = int(rng.integers(8, 30)), int(rng.integers(1, 6))
    ids = np.arange(n_p) + 100
    fresh = 200
    gi, ti, gb, tb = [], [], [], []
    for _ in range(n_t):
        g = np.flatnonzero(rng.random(n_p) < 0.85)
        boxes = np.c_[g * 300.0 + rng.normal(0, 3, len(g)), rng.normal(0, 3, len(g)), np.full((len(g), 2), 50.0)]
        r = rng.random()
        if r < 0.1 and n_p > 1:
            a, b = rng.choice(n_p, 2, replace=False)
            ids[[a, b]] = ids[[b, a]]
        elif r < 0.2:
            ids[rng.integers(n_p)] = fresh
            fresh += 1
        det = rng.random(len(g)) < 0.85
        t_boxes = boxes[det] + rng.normal(0, 9, (int(det.sum()), 4)) * [1, 1, 0.3, 0.3]
        n_fp = int(rng.integers(0, 3))
        t_ids = np.r_[ids[g[det]], rng.choice(np.arange(900, 906), n_fp, replace=False)]
        t_boxes = np.r_[t_boxes, np.c_[np.full(n_fp, 5000.0) + 300 * np.arange(n_fp), np.zeros(n_fp),
                                       np.full((n_fp, 2), 50.0)]]
        gi.append(g.astype(np.int64) + 1)
        gb.append(boxes)
        ti.append(t_ids.astype(np.int64))
        tb.append(t_boxes)
    return gi, ti, gb, tb


def to_frames(gi, ti, gb, tb) -> list[TrackFrame]:
    return [TrackFrame(g, t, box_iou_xywh(a, b)) for g, t, a, b in zip(gi, ti, gb, tb)]


def trackeval_data(frames: list[TrackFrame]) -> dict:
    """The dict a TrackEval dataset's get_preprocessed_seq_data hands to the metrics (contiguous 0-based ids)."""
    ug = np.unique(np.concatenate([f.gt_ids for f in frames]))
    ut = np.unique(np.concatenate([f.tr_ids for f in frames]))
    return {
        "num_timesteps": len(frames),
        "num_gt_ids": len(ug), "num_tracker_ids": len(ut),
        "num_gt_dets": sum(len(f.gt_ids) for f in frames), "num_tracker_dets": sum(len(f.tr_ids) for f in frames),
        "gt_ids": [np.searchsorted(ug, f.gt_ids) for f in frames],
        "tracker_ids": [np.searchsorted(ut, f.tr_ids) for f in frames],
        "similarity_scores": [f.sim for f in frames],
    }


def motmetrics_summary(frames: list[TrackFrame]) -> dict:
    acc = mm.MOTAccumulator(auto_id=True)
    for f in frames:
        d = 1.0 - f.sim  # what mm.distances.iou_matrix(..., max_iou=0.5) returns (it calls the removed np.asfarray)
        d[d > 0.5] = np.nan
        acc.update(f.gt_ids, f.tr_ids, d)
    names = ["mota", "motp", "idf1", "num_switches", "num_false_positives", "num_misses"]
    return mm.metrics.create().compute(acc, metrics=names, return_dataframe=False)


CLEAR_FIELDS = {"mota": "MOTA", "motp": "MOTP", "moda": "MODA", "smota": "sMOTA", "recall": "CLR_Re",
                "precision": "CLR_Pr", "f1": "CLR_F1", "tp": "CLR_TP", "fn": "CLR_FN", "fp": "CLR_FP",
                "idsw": "IDSW", "frag": "Frag", "mt": "MT", "pt": "PT", "ml": "ML", "motp_sum": "MOTP_sum"}


@pytest.mark.parametrize("seed", range(60))
def test_clear_and_identity_match_trackeval(seed):
    frames = to_frames(*contested_tracks(np.random.default_rng(seed)))
    data = trackeval_data(frames)
    ref_c = trackeval.metrics.CLEAR({"PRINT_CONFIG": False}).eval_sequence(data)
    ref_i = trackeval.metrics.Identity({"PRINT_CONFIG": False}).eval_sequence(data)
    ours_c, ours_i = clear_mot(frames), identity_scores(frames)
    for ours, theirs in CLEAR_FIELDS.items():
        assert getattr(ours_c, ours) == pytest.approx(float(ref_c[theirs]), abs=1e-12), ours
    for k in ("idf1", "idp", "idr", "idtp", "idfn", "idfp"):
        assert getattr(ours_i, k) == pytest.approx(float(ref_i[k.upper()]), abs=1e-12), k


@pytest.mark.parametrize("seed", range(50))
def test_clear_and_identity_match_motmetrics(seed):
    frames = to_frames(*separated_tracks(np.random.default_rng(1000 + seed)))
    ref = motmetrics_summary(frames)
    c, i = clear_mot(frames), identity_scores(frames)
    assert c.mota == pytest.approx(ref["mota"], abs=1e-12)
    assert 1.0 - c.motp == pytest.approx(ref["motp"], abs=1e-12)  # motmetrics: mean distance 1 - IoU
    assert i.idf1 == pytest.approx(ref["idf1"], abs=1e-12)
    assert (c.idsw, c.fp, c.fn) == (ref["num_switches"], ref["num_false_positives"], ref["num_misses"])


def test_idf1_matches_motmetrics_on_contested_tracks():
    # the global trajectory matching does not depend on the per-frame matching rule, so it agrees here too
    for seed in range(10):
        frames = to_frames(*contested_tracks(np.random.default_rng(500 + seed)))
        assert identity_scores(frames).idf1 == pytest.approx(motmetrics_summary(frames)["idf1"], abs=1e-12)


def test_box_iou_matches_trackeval():
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0, 50, (6, 4)), rng.uniform(0, 50, (4, 4))
    a[0, 2] = 0.0  # an empty box
    ref = trackeval.datasets._base_dataset._BaseDataset._calculate_box_ious(a.copy(), b.copy(), box_format="xywh")
    np.testing.assert_allclose(box_iou_xywh(a, b), ref, rtol=0, atol=1e-15)


# --- per-joint MOTA (poseval) --------------------------------------------------------------------------------

def poseval_reference(frames: list[PoseFrame], n_joints: int, *, skip_last: bool, placeholder: bool) -> dict:
    """poseval assignGTmulti + computeMetrics for one sequence, with motmetrics' MOTAccumulator as poseval uses it.

    MOTP: poseval sums ``acc.events['D']``; with motmetrics >= 1.2 that also holds RAW events, so the sum is
    taken over MATCH and SWITCH events, which is what ``events`` held in the motmetrics poseval was written for.
    """
    accs = [mm.MOTAccumulator(auto_id=True) for _ in range(n_joints)]
    for f in (frames[:-1] if skip_last else frames):
        for j in range(n_joints):
            if placeholder and (len(f.gt_ids) == 0 or len(f.pred_ids) == 0):
                accs[j].update([0], [0], np.full((1, 1), np.nan))
                continue
            gi = [g for g in range(len(f.gt_ids)) if not np.isnan(f.gt_joints[g, j]).any()]
            pi = [p for p in range(len(f.pred_ids)) if not np.isnan(f.pred_joints[p, j]).any()]
            dist = np.full((len(gi), len(pi)), np.nan)
            for a, g in enumerate(gi):
                for b, p in enumerate(pi):
                    d = np.linalg.norm(np.subtract(f.gt_joints[g, j], f.pred_joints[p, j])) / f.head_sizes[g]
                    if d <= 0.5:
                        dist[a, b] = d
            accs[j].update(f.gt_ids[gi].tolist(), f.pred_ids[pi].tolist(), dist)
    names = ["num_misses", "num_switches", "num_false_positives", "num_objects", "num_detections"]
    mh = mm.metrics.create()
    out = {k: np.zeros(n_joints) for k in ("mota", "motp", "precision", "recall")}
    for j, acc in enumerate(accs):
        mid = mh.compute(acc, metrics=names, return_dataframe=False, name="acc")
        ev = acc.mot_events
        s = ev[ev.Type.isin(["MATCH", "SWITCH"])]["D"].sum()
        num_obj = mid["num_objects"] if mid["num_objects"] > 0 else np.nan
        num_fp, num_det = mid["num_false_positives"], mid["num_detections"]
        out["mota"][j] = 100 * (1.0 - (mid["num_misses"] + mid["num_switches"] + num_fp) / num_obj)
        out["motp"][j] = 0.0 if num_det == 0 or np.isnan(s) else 100 * (1.0 - s / num_det)
        total_det = num_fp + num_det if num_fp + num_det > 0 else np.nan
        out["precision"][j] = 100 * num_det / total_det
        out["recall"][j] = 100 * num_det / num_obj
    out["total"] = {k: float(v[~np.isnan(v)].mean()) if (~np.isnan(v)).any() else np.nan for k, v in out.items()}
    return out


def random_pose_sequence(rng: np.random.Generator, n_joints: int) -> list[PoseFrame]:
    n_t, n_p = int(rng.integers(4, 12)), int(rng.integers(1, 4))
    centre = rng.uniform(0, 40, (n_p, 2))
    offsets = rng.normal(0, 15, (n_p, n_joints, 2))
    pred_ids = np.arange(n_p) + 10
    out = []
    for _ in range(n_t):
        centre += rng.normal(0, 3, centre.shape)
        g = np.flatnonzero(rng.random(n_p) < 0.85)
        gt = centre[g, None] + offsets[g]
        gt[rng.random(gt.shape[:2]) < 0.2] = np.nan
        if rng.random() < 0.3 and n_p > 1:
            a, b = rng.choice(n_p, 2, replace=False)
            pred_ids[[a, b]] = pred_ids[[b, a]]
        p = np.flatnonzero(rng.random(n_p) < (0.0 if rng.random() < 0.1 else 0.85))
        pr = centre[p, None] + offsets[p] + rng.normal(0, 5, (len(p), n_joints, 2))
        pr[rng.random(pr.shape[:2]) < 0.15] = np.nan
        out.append(PoseFrame(g.astype(np.int64), gt, rng.uniform(15, 30, len(g)), pred_ids[p].copy(), pr))
    return out


@pytest.mark.parametrize("strict", [True, False])
def test_pose_tracking_mota_matches_poseval_reference(strict):
    n_joints = 4
    for seed in range(12):
        frames = random_pose_sequence(np.random.default_rng(seed + (0 if strict else 77)), n_joints)
        ours = pose_tracking_mota(frames, skip_last_frame=strict, empty_frame_placeholder=strict)
        ref = poseval_reference(frames, n_joints, skip_last=strict, placeholder=strict)
        for k in ("mota", "motp", "precision", "recall"):
            np.testing.assert_allclose(getattr(ours, k), ref[k], rtol=0, atol=1e-12, equal_nan=True, err_msg=k)
            np.testing.assert_allclose(ours.total[k], ref["total"][k], rtol=0, atol=1e-12, equal_nan=True)


def test_pose_tracking_toy_counts_and_frame_correctness():
    # one person, two joints, head size 10 (threshold 5 px); frame 1 switches id, frame 2 misses joint 1
    gt = np.array([[[0.0, 0.0], [10.0, 0.0]]])
    frames = [PoseFrame(np.array([1]), gt, np.array([10.0]), np.array([7]), gt + 1.0),
              PoseFrame(np.array([1]), gt, np.array([10.0]), np.array([8]), gt + 1.0),
              PoseFrame(np.array([1]), gt, np.array([10.0]), np.array([8]), gt + [[[0, 0], [9.0, 0]]])]
    r = pose_tracking_mota(frames, skip_last_frame=False)
    assert r.num_switches.tolist() == [1, 1] and r.num_misses.tolist() == [0, 1]
    assert r.num_false_positives.tolist() == [0, 1] and r.num_objects.tolist() == [3, 3]
    np.testing.assert_allclose(r.mota, [100 * (1 - 1 / 3), 100 * (1 - 3 / 3)])
    assert r.total["mota"] == pytest.approx(np.mean(r.mota))
    assert r.pooled["mota"] == pytest.approx(100 * (1 - 4 / 6))
    np.testing.assert_allclose(r.frame_correct(), [1.0, 0.0, 0.5])
    assert r.table(["a", "b"])["mota"]["total"] == r.total["mota"]
    # strict poseval drops the last frame of the sequence
    assert pose_tracking_mota(frames).num_objects.tolist() == [2, 2]


def test_pose_tracking_on_posetrack18_sample_is_perfect_for_the_ground_truth():
    data = json.loads((SAMPLE / "test_posetrack18_val.json").read_text())
    image = data["images"][0]["id"]
    anns = [a for a in data["annotations"] if a["image_id"] == image]
    kp = np.array([a["keypoints"] for a in anns], dtype=float).reshape(len(anns), -1, 3)
    joints = np.where(kp[..., 2:] > 0, kp[..., :2], np.nan)  # (G, 17, 2); v = 0 means not annotated
    ids = np.array([a["track_id"] for a in anns])
    heads = head_size_xywh(np.array([a["bbox_head"] for a in anns], dtype=float))
    f = PoseFrame(ids, joints, heads, ids[::-1] + 50, joints[::-1] + 1.0)
    r = pose_tracking_mota([f, f])
    assert r.total["mota"] == pytest.approx(100.0) and r.total["recall"] == pytest.approx(100.0)


# --- per-action accuracy -------------------------------------------------------------------------------------

def test_action_tracking_accuracy():
    labels = ["jump", "jump", "", "spin", "spin", "jump"]
    correct = np.array([1.0, 0.5, 0.0, 1.0, np.nan, 0.0])
    res = action_tracking_accuracy(labels, correct, weights=np.array([2, 2, 1, 3, 3, 4]))
    assert set(res) == {"jump", "spin"}
    assert res["jump"].accuracy == pytest.approx((2 * 1 + 2 * 0.5 + 0) / 8)
    assert (res["jump"].n_frames, res["jump"].n_segments) == (3, 2)
    assert (res["spin"].accuracy, res["spin"].n_frames, res["spin"].n_segments) == (1.0, 1, 1)


# --- DTW and the pose-curve fit rate -------------------------------------------------------------------------

def naive_dtw(a: np.ndarray, b: np.ndarray, window: int | None = None) -> float:
    n, m = len(a), len(b)
    d = [[math.inf] * (m + 1) for _ in range(n + 1)]
    d[0][0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            if window is not None and abs(i - j) > window:
                continue
            c = math.sqrt(sum((float(x) - float(y)) ** 2 for x, y in zip(a[i - 1], b[j - 1])))
            d[i][j] = c + min(d[i - 1][j - 1], d[i - 1][j], d[i][j - 1])
    return d[n][m]


@pytest.mark.parametrize("seed", range(25))
def test_dtw_matches_naive_dp(seed):
    rng = np.random.default_rng(seed)
    n, m, dim = int(rng.integers(1, 25)), int(rng.integers(1, 25)), int(rng.integers(1, 4))
    a, b = rng.normal(size=(n, dim)), rng.normal(size=(m, dim))
    window = None if seed % 2 else abs(n - m) + int(rng.integers(0, 4))
    ref = naive_dtw(a, b, window)
    assert dtw_distance(a, b, window=window) == pytest.approx(ref, rel=1e-12, abs=1e-12)
    dist, path = dtw_path(a, b, window=window)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert ((steps >= 0) & (steps <= 1)).all() and (steps.sum(axis=1) >= 1).all()
    assert np.linalg.norm(a[path[:, 0]] - b[path[:, 1]], axis=1).sum() == pytest.approx(dist, rel=1e-12)
    assert normalised_dtw(a, b, window=window) == pytest.approx(dist / len(path))
    if window is not None:
        assert (np.abs(path[:, 0] - path[:, 1]) <= window).all()


def test_pose_curve_fit_rate():
    t = np.linspace(0, 2 * np.pi, 100)
    ref = np.c_[np.sin(t), np.cos(t)]          # amplitude: norm of the peak-to-peak range, about (2, 2)
    pred = ref.copy()
    pred[:10] += 0.2                            # 0.2 * sqrt(2) / (2 * sqrt(2)) = 10 % off on 10 frames
    assert pose_curve_fit_rate(pred, ref) == pytest.approx(0.9)
    dev = pose_curve_deviation(pred, ref, scale=2 * np.sqrt(2))
    np.testing.assert_allclose(dev[:10], 0.1)
    np.testing.assert_allclose(dev[10:], 0.0, atol=1e-15)
    late = np.c_[np.sin(t - 0.3), np.cos(t - 0.3)]  # the same motion performed later
    assert pose_curve_fit_rate(late, ref) < 0.5 < pose_curve_fit_rate(late, ref, align="dtw")


# --- bad input -----------------------------------------------------------------------------------------------

def test_bad_input_raises_metric_error():
    with pytest.raises(MetricError, match=r"expected sim of shape \(G, H\) = \(2, 1\), got \(1, 2\)"):
        clear_mot([([1, 2], [3], [[0.5, 0.5]])])
    with pytest.raises(MetricError, match="NaN"):
        identity_scores([([1], [3], [[np.nan]])])
    with pytest.raises(MetricError, match=r"similarities in \[0, 1\]"):
        clear_mot([([1], [3], [[2.0]])])
    with pytest.raises(MetricError, match="unique ids"):
        clear_mot([([1, 1], [3], [[0.5], [0.5]])])
    with pytest.raises(MetricError, match=r"boxes of shape \(N, 4\)"):
        box_iou_xywh(np.zeros((2, 3)), np.zeros((1, 4)))
    gt = np.zeros((1, 2, 2))
    with pytest.raises(MetricError, match="head sizes > 0"):
        pose_tracking_mota([PoseFrame(np.array([1]), gt, np.array([-3.0]), np.array([1]), gt)])
    with pytest.raises(MetricError, match=r"pred_joints of shape \(1, J, 2\)"):
        pose_tracking_mota([PoseFrame(np.array([1]), gt, np.array([3.0]), np.array([1]), np.zeros((2, 2, 2)))])
    with pytest.raises(MetricError, match="same number of channels"):
        dtw_distance(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(MetricError, match="admits no path"):
        dtw_distance(np.zeros(3), np.zeros(8), window=2)
    with pytest.raises(MetricError, match="non-finite"):
        dtw_distance(np.array([0.0, np.nan]), np.zeros(2))
    with pytest.raises(MetricError, match="same length"):
        pose_curve_fit_rate(np.zeros(4), np.arange(5.0))
    with pytest.raises(MetricError, match="same length T"):
        action_tracking_accuracy(["a"], np.array([1.0, 0.0]))
