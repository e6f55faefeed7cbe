"""Keypoint HOTA (bench.metrics.pose_hota) equals a transcription of PoseTrack21's evaluation kit (anDoer/PoseTrack21,
``eval/posetrack21/posetrack21/trackeval``: ``datasets/posetrack.py`` builds ``data``, ``metrics/hota_pose.py``
scores it) on seeded random sequences, to 1e-12, per threshold, per joint and in the total column, per sequence
and combined.

Every random frame has at least one ground-truth person and at least one prediction. A frame with predictions and
no ground truth is the module's documented difference, so it is left out (the kit as written cannot even build
``data`` for a labelled frame without a ground-truth person: ``_calculate_pckh`` asserts ``len(head_sizes_t)``, and
that frame's head sizes are ``None``). A frame with ground truth and no prediction is the module's second documented
difference, pinned by the last test (each side's numbers derived there).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from bench.metrics.pose_hota import PoseHotaResult, combine_pose_hota, pose_hota
from bench.metrics.tracking import PoseFrame, head_size_xywh

N_JOINTS = 15
ARRAY_LABELS = np.arange(0.05, 0.99, 0.05)             # HOTAeypoints.array_labels
FLOAT_ARRAY_FIELDS = ["HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA"]   # those feeding HOTA
INTEGER_ARRAY_FIELDS = ["HOTA_TP", "HOTA_FN", "HOTA_FP"]
OURS = {"HOTA": "hota", "DetA": "det_a", "AssA": "ass_a", "DetRe": "det_re", "DetPr": "det_pr", "AssRe": "ass_re",
        "AssPr": "ass_pr", "LocA": "loc_a", "HOTA_TP": "tp", "HOTA_FN": "fn", "HOTA_FP": "fp"}


# ------------------------------------------------ the kit, transcribed (np.float -> float, np.int -> int)

def kit_head_size(x1, y1, x2, y2):
    """PoseTrack._get_head_size."""
    return 0.6 * np.linalg.norm(np.subtract([x2, y2], [x1, y1]))


def kit_count_valid_joints(joints):
    """utils.count_valid_joints."""
    return np.sum((joints[:, :, 0] > 0) & (joints[:, :, 1] > 0), axis=0)


def kit_distances(gt_dets_t, tracker_dets_t, head_sizes_t):
    """PoseTrack._calculate_pckh, its distances (the PCKh and matches it also returns do not feed HOTA): head-size
    normalised, ``inf`` where either joint is missing (x <= 0 or y <= 0)."""
    assert len(gt_dets_t) == len(head_sizes_t)
    dist = np.full((len(gt_dets_t), len(tracker_dets_t), N_JOINTS), np.inf)
    joint_has_gt = (gt_dets_t[:, :, 0] > 0) & (gt_dets_t[:, :, 1] > 0)
    joint_has_pr = (tracker_dets_t[:, :, 0] > 0) & (tracker_dets_t[:, :, 1] > 0)
    for gt_i in range(len(gt_dets_t)):
        head_size_i = head_sizes_t[gt_i]
        for det_i in range(len(tracker_dets_t)):
            for j in range(N_JOINTS):
                if joint_has_gt[gt_i, j] and joint_has_pr[det_i, j]:
                    gt_point = gt_dets_t[gt_i, j, :2]
                    det_point = tracker_dets_t[det_i, j, :2]
                    dist[gt_i, det_i, j] = np.linalg.norm(np.subtract(gt_point, det_point)) / head_size_i
    return dist


def kit_data(seq: list[dict]) -> dict:
    """The kit's ``data`` for one sequence of frames ``{gt_ids, gt (G, 15, 2), head_boxes (G, 4) xywh, pr_ids,
    pr (P, 15, 2)}``, 0 where a joint is missing.

    PoseTrack._load_raw_file (per frame ids and (N, 15, 3) dets, the 17 -> 15 joint deletion already done; a frame
    without annotations gets empty ids, (0, 15, 3) dets and no head sizes), get_raw_seq_data (every frame labelled,
    no ignore regions: remove_empty_frames and remove_ignored_points change nothing; keypoint distances per frame)
    and get_preprocessed_seq_data (ids relabelled to 0.. in sorted order, counts of dets, ids and valid joints)."""
    n_t = len(seq)
    raw = {k: [None] * n_t for k in ("gt_ids", "gt_dets", "head_sizes", "tracker_ids", "tracker_dets")}
    for t, f in enumerate(seq):
        for is_gt in (True, False):
            ids, xy = (f["gt_ids"], f["gt"]) if is_gt else (f["pr_ids"], f["pr"])
            key_ids, key_dets = ("gt_ids", "gt_dets") if is_gt else ("tracker_ids", "tracker_dets")
            if len(ids) > 0:
                # third column: GT visibility / tracker scores, unused by pose HOTA
                raw[key_dets][t] = np.concatenate([np.asarray(xy, float), np.ones((len(ids), N_JOINTS, 1))], axis=2)
                raw[key_ids][t] = np.array(ids)
                if is_gt:
                    raw["head_sizes"][t] = [kit_head_size(x1, y1, x1 + w, y1 + h) for x1, y1, w, h in f["head_boxes"]]
            else:
                raw[key_dets][t] = np.empty((0, N_JOINTS, 3))
                raw[key_ids][t] = np.empty(0).astype(int)
    raw["keypoint_distances"] = [kit_distances(g, p, h) for g, p, h in
                                 zip(raw["gt_dets"], raw["tracker_dets"], raw["head_sizes"])]

    # get_preprocessed_seq_data
    data = {k: list(raw[k]) for k in ("gt_ids", "tracker_ids", "gt_dets", "tracker_dets", "keypoint_distances")}
    unique_gt_ids, unique_tracker_ids = [], []
    num_gt_dets = num_tracker_dets = 0
    num_gt_joints = np.zeros([N_JOINTS], dtype=int)
    num_tracker_joints = np.zeros([N_JOINTS], dtype=int)
    for t in range(n_t):
        unique_gt_ids += list(np.unique(data["gt_ids"][t]))
        unique_tracker_ids += list(np.unique(data["tracker_ids"][t]))
        num_tracker_dets += len(data["tracker_ids"][t])
        num_gt_dets += len(data["gt_ids"][t])
    # the kit relabels GT and tracker ids the same way (two copies of one block there): ids -> 0.., joints counted
    for side, unique in (("gt", unique_gt_ids), ("tracker", unique_tracker_ids)):
        if len(unique) > 0:
            unique = np.unique(unique)
            id_map = np.nan * np.ones((np.max(unique) + 1))
            id_map[unique] = np.arange(len(unique))
            for t in range(n_t):
                if len(data[f"{side}_ids"][t]) > 0:
                    data[f"{side}_ids"][t] = id_map[data[f"{side}_ids"][t]].astype(int)
                    (num_gt_joints if side == "gt" else num_tracker_joints)[:] += \
                        kit_count_valid_joints(data[f"{side}_dets"][t])
        if side == "gt":
            unique_gt_ids = unique
        else:
            unique_tracker_ids = unique
    data.update(num_tracker_dets=num_tracker_dets, num_gt_dets=num_gt_dets, num_tracker_ids=len(unique_tracker_ids),
                num_gt_ids=len(unique_gt_ids), num_timesteps=n_t, num_gt_joints=num_gt_joints,
                num_tracker_joints=num_tracker_joints)
    return data


def kit_distance2sim(distance_mtx):
    """HOTAeypoints.distance2sim."""
    m = (-1 / 0.5001)
    return np.maximum(m * distance_mtx + 1, 0)


def kit_eval_sequence(data: dict) -> dict:
    """HOTAeypoints.eval_sequence, less what feeds none of HOTA, DetA, AssA, LocA and their parts: the global
    alignment (``potential_matches_count``: computed, but the Hungarian runs on the similarity alone), the
    fragmentation counts (FragA, FA-HOTA) and the (0) fields."""
    n_a = len(ARRAY_LABELS)
    res = {field: np.zeros((n_a, N_JOINTS), dtype=float) for field in FLOAT_ARRAY_FIELDS + INTEGER_ARRAY_FIELDS}
    if data["num_tracker_dets"] == 0:
        res["HOTA_FN"] = data["num_gt_joints"][None, :] * np.ones((n_a, N_JOINTS), dtype=float)
        res["LocA"] = np.ones((n_a, N_JOINTS), dtype=float)
        return kit_compute_final_fields(res, compute_avg=True)
    if data["num_gt_dets"] == 0:
        res["HOTA_FP"] = data["num_tracker_joints"][None, :] * np.ones((n_a, N_JOINTS), dtype=float)
        res["LocA"] = np.ones((n_a, N_JOINTS), dtype=float)
        return kit_compute_final_fields(res, compute_avg=True)

    gt_id_count = np.zeros((data["num_gt_ids"], 1, N_JOINTS))
    tracker_id_count = np.zeros((1, data["num_tracker_ids"], N_JOINTS))
    keypoint_similarity = []
    for t, (gt_ids_t, tracker_ids_t) in enumerate(zip(data["gt_ids"], data["tracker_ids"])):
        keypoint_similarity.append(kit_distance2sim(data["keypoint_distances"][t]))
        gt_joints = data["gt_dets"][t]
        tracker_joints = data["tracker_dets"][t]
        valid_gt_kpts = (gt_joints[:, :, 0] > 0) & (gt_joints[:, :, 1] > 0)
        valid_tracker_kpts = (tracker_joints[:, :, 0] > 0) & (tracker_joints[:, :, 1] > 0)
        gt_id_count[gt_ids_t, 0] += valid_gt_kpts
        if len(tracker_ids_t) > 0:
            tracker_id_count[0, tracker_ids_t] += valid_tracker_kpts
    matches_counts = [np.zeros((data["num_gt_ids"], data["num_tracker_ids"], N_JOINTS)) for _ in ARRAY_LABELS]

    for t, (gt_ids_t, tracker_ids_t) in enumerate(zip(data["gt_ids"], data["tracker_ids"])):
        num_gt_joints = data["num_gt_joints"]
        num_tracker_joints = data["num_tracker_joints"]
        gt_kpts_t = data["gt_dets"][t]
        det_kpts_t = data["tracker_dets"][t]
        num_gt_joints_t = np.sum((gt_kpts_t[:, :, 0] > 0) & (gt_kpts_t[:, :, 1] > 0), axis=0)
        num_det_joints_t = np.sum((det_kpts_t[:, :, 0] > 0) & (det_kpts_t[:, :, 1] > 0), axis=0)
        if len(gt_ids_t) == 0:
            for a, alpha in enumerate(ARRAY_LABELS):
                res["HOTA_FP"][a] += num_tracker_joints           # the whole sequence's count (sic)
            continue
        if len(tracker_ids_t) == 0:
            for a, alpha in enumerate(ARRAY_LABELS):
                res["HOTA_FN"][a] += num_gt_joints                # the whole sequence's count (sic)
            continue
        similarity = keypoint_similarity[t]
        score_mat = similarity
        for j in range(N_JOINTS):
            match_rows, match_cols = linear_sum_assignment(-score_mat[:, :, j])
            for a, alpha in enumerate(ARRAY_LABELS):
                actually_matched_mask = similarity[match_rows, match_cols, j] >= alpha - np.finfo("float").eps
                alpha_match_rows = match_rows[actually_matched_mask]
                alpha_match_cols = match_cols[actually_matched_mask]
                num_matches = len(alpha_match_rows)
                res["HOTA_TP"][a][j] += num_matches
                res["HOTA_FN"][a][j] += num_gt_joints_t[j] - num_matches
                res["HOTA_FP"][a][j] += num_det_joints_t[j] - num_matches
                if num_matches > 0:
                    res["LocA"][a][j] += sum(similarity[alpha_match_rows, alpha_match_cols, j])
                    matches_counts[a][gt_ids_t[alpha_match_rows], tracker_ids_t[alpha_match_cols], j] += 1

    for a, alpha in enumerate(ARRAY_LABELS):
        matches_count = matches_counts[a]
        tpa_fna_fpa = np.maximum(1, gt_id_count + tracker_id_count - matches_count)
        ass_a = matches_count / tpa_fna_fpa
        res["AssA"][a] = np.sum(np.sum(matches_count * ass_a, 0), 0) / np.maximum(1, res["HOTA_TP"][a])
        ass_re = matches_count / np.maximum(1, gt_id_count)
        res["AssRe"][a] = np.sum(np.sum(matches_count * ass_re, 0), 0) / np.maximum(1, res["HOTA_TP"][a])
        ass_pr = matches_count / np.maximum(1, tracker_id_count)
        res["AssPr"][a] = np.sum(np.sum(matches_count * ass_pr, 0), 0) / np.maximum(1, res["HOTA_TP"][a])
    res["LocA"] = np.maximum(1e-10, res["LocA"]) / np.maximum(1e-10, res["HOTA_TP"])
    return kit_compute_final_fields(res, compute_avg=True)


def kit_compute_final_fields(res: dict, compute_avg: bool) -> dict:
    """HOTAeypoints._compute_final_fields (DetRe, DetPr, DetA, HOTA; with compute_avg the total column: the mean over
    joints of the float fields, the sum of the counts)."""
    res["DetRe"] = res["HOTA_TP"] / np.maximum(1, res["HOTA_TP"] + res["HOTA_FN"])
    res["DetPr"] = res["HOTA_TP"] / np.maximum(1, res["HOTA_TP"] + res["HOTA_FP"])
    res["DetA"] = res["HOTA_TP"] / np.maximum(1, res["HOTA_TP"] + res["HOTA_FN"] + res["HOTA_FP"])
    res["HOTA"] = np.sqrt(res["DetA"] * res["AssA"])
    if compute_avg:
        for k, v in res.items():
            if k in FLOAT_ARRAY_FIELDS:
                res[k] = np.append(v, np.mean(v, axis=1, keepdims=True), axis=1)
            if k in INTEGER_ARRAY_FIELDS:
                res[k] = np.append(v, np.sum(v, axis=1, keepdims=True), axis=1)
    return res


def kit_combine_sequences(all_res: dict) -> dict:
    """HOTAeypoints.combine_sequences with _BaseMetric._combine_sum / _combine_weighted_av."""
    res = {field: sum([all_res[k][field] for k in all_res.keys()]) for field in INTEGER_ARRAY_FIELDS}
    for field in ["AssRe", "AssPr", "AssA"]:
        res[field] = sum([all_res[k][field] * all_res[k]["HOTA_TP"] for k in all_res.keys()]) / np.maximum(
            1.0, res["HOTA_TP"])
    loca_weighted_sum = sum([all_res[k]["LocA"] * all_res[k]["HOTA_TP"] for k in all_res.keys()])
    res["LocA"] = np.maximum(1e-10, loca_weighted_sum) / np.maximum(1e-10, res["HOTA_TP"])
    return kit_compute_final_fields(res, compute_avg=False)


# ---------------------------------------------------------------- random sequences, in both forms

def random_sequence(seed: int) -> list[dict]:
    """10-20 frames of 2-4 people close together (so joints of different people compete in the matching), entering
    and leaving (person 0 stays throughout); predictions with noise up to 0.6 head sizes (similarities over [0, 1]),
    missed people, two ids swapped from one frame on, a track re-identified under a new id, lingering false
    positives, missing joints on both sides and, for even seeds, one joint never predicted."""
    rng = np.random.default_rng(seed)
    n_t, n_p = int(rng.integers(10, 21)), int(rng.integers(2, 5))
    gt_ids = rng.choice(np.arange(1, 60), n_p, replace=False)
    start = np.where(np.arange(n_p) == 0, 0, rng.integers(0, n_t // 2, n_p))
    stop = np.where(np.arange(n_p) == 0, n_t, rng.integers(n_t // 2 + 1, n_t + 1, n_p))
    centre = rng.uniform(250, 330, (n_p, 2))
    velocity = rng.uniform(-5, 5, (n_p, 2))
    skeleton = rng.uniform(-40, 40, (n_p, N_JOINTS, 2))
    head_wh = rng.uniform(15, 40, (n_p, 2))
    track = rng.choice(np.arange(100, 200), n_p, replace=False)          # predicted id of each person
    swap_at, swap = int(rng.integers(1, n_t)), rng.choice(n_p, 2, replace=False)
    reid_at, reid = int(rng.integers(1, n_t)), int(rng.integers(n_p))
    fp_ids = [300, 301]
    dead = int(rng.integers(N_JOINTS)) if seed % 2 == 0 else None
    seq = []
    for t in range(n_t):
        if t == swap_at:
            track[swap] = track[swap[::-1]]
        if t == reid_at:
            track[reid] = 250 + t
        here = [i for i in range(n_p) if start[i] <= t < stop[i]]
        true = centre[here, None] + velocity[here, None] * t + skeleton[here]
        gt = np.where(rng.random(true.shape[:2])[..., None] < 0.15, 0.0, true)
        boxes = np.concatenate([true[:, 0] - 10 + rng.uniform(0, 1, (len(here), 2)),
                                head_wh[here] * rng.uniform(0.9, 1.1, (len(here), 2))], axis=1)
        kept = [k for k in range(len(here)) if rng.random() > 0.15] or [0]
        heads = head_size_xywh(boxes)
        r = 0.6 * rng.random((len(kept), N_JOINTS, 1)) ** 2 * heads[kept, None, None]    # median 0.15 heads
        phi = rng.uniform(0, 2 * np.pi, (len(kept), N_JOINTS, 1))
        pr = true[kept] + r * np.concatenate([np.cos(phi), np.sin(phi)], axis=2)
        pr_ids = [int(track[here[k]]) for k in kept]
        for fid in fp_ids:                                   # false positives near someone, ids that linger
            if rng.random() < 0.25:
                pr = np.concatenate([pr, true[rng.integers(len(here))][None] + rng.normal(0, 8, (1, N_JOINTS, 2))])
                pr_ids.append(fid)
        pr = np.where(rng.random(pr.shape[:2])[..., None] < 0.1, 0.0, pr)
        if dead is not None:
            pr[:, dead] = 0.0
        seq.append({"gt_ids": [int(gt_ids[i]) for i in here], "gt": gt, "head_boxes": boxes, "pr_ids": pr_ids,
                    "pr": pr})
    return seq


def pose_frames(seq: list[dict]) -> list[PoseFrame]:
    """The same frames as PoseFrame: NaN where the kit has a missing (zero) joint; head sizes by head_size_xywh."""
    def nan(xy):
        xy = np.asarray(xy, float).reshape(-1, N_JOINTS, 2)
        return np.where((xy <= 0).any(-1, keepdims=True), np.nan, xy)

    return [PoseFrame(np.array(f["gt_ids"], int), nan(f["gt"]),
                      head_size_xywh(np.asarray(f["head_boxes"], float).reshape(-1, 4)),
                      np.array(f["pr_ids"], int), nan(f["pr"])) for f in seq]


def assert_agree(ours: PoseHotaResult, kit: dict) -> float:
    """Every per-threshold array, every joint and the total, and the summaries; returns the largest difference."""
    worst = 0.0
    for theirs, mine in OURS.items():
        a, b = getattr(ours, mine), np.asarray(kit[theirs], float)
        assert a.shape == b.shape == (len(ARRAY_LABELS), N_JOINTS + 1), theirs
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=theirs)
        worst = max(worst, float(np.max(np.abs(a - b))))
    for j in range(N_JOINTS + 1):
        s = ours.summary(j)
        for name in FLOAT_ARRAY_FIELDS:
            assert s[name] == pytest.approx(float(np.mean(kit[name][:, j])), abs=1e-12), (name, j)
    return worst


# ---------------------------------------------------------------- tests

def test_the_random_sequences_exercise_the_metric():
    seq = random_sequence(0)
    sims = np.concatenate([kit_distance2sim(d).ravel() for d in kit_data(seq)["keypoint_distances"]])
    sims = sims[sims > 0]
    assert len(sims) > 100 and sims.min() < 0.1 and sims.max() > 0.9
    assert all(len(f["gt_ids"]) and len(f["pr_ids"]) for s in range(12) for f in random_sequence(s))
    r = pose_hota(pose_frames(seq))
    assert 0.05 < r.summary()["HOTA"] < 0.95 and r.summary()["AssA"] < 1


@pytest.mark.parametrize("seed", range(12))
def test_a_sequence_scores_as_in_the_kit(seed):
    seq = random_sequence(seed)
    assert_agree(pose_hota(pose_frames(seq)), kit_eval_sequence(kit_data(seq)))


def test_sequences_combine_as_in_the_kit():
    seqs = [random_sequence(100 + s) for s in range(5)]
    ours = combine_pose_hota([pose_hota(pose_frames(s)) for s in seqs])
    kit = kit_combine_sequences({str(i): kit_eval_sequence(kit_data(s)) for i, s in enumerate(seqs)})
    assert_agree(ours, kit)


def test_no_prediction_in_the_sequence_scores_as_in_the_kit():
    seq = [dict(f, pr_ids=[], pr=np.zeros((0, N_JOINTS, 2))) for f in random_sequence(3)]
    assert_agree(pose_hota(pose_frames(seq)), kit_eval_sequence(kit_data(seq)))


def test_a_frame_with_ground_truth_and_no_prediction_is_the_documented_difference():
    """One person, all joints, two frames: predicted exactly in the first, not at all in the second. Ours: TP 1,
    FN 1 per joint (DetA 1/2). The kit (hota_pose.py eval_sequence, ``if len(tracker_ids_t) == 0:
    res['HOTA_FN'][a] += num_gt_joints``) adds the whole sequence's GT joint count, once per such frame: FN 2
    (DetA 1/3). bench.metrics.pose_hota documents this as a deliberate difference."""
    pose = 100 + 10 * np.arange(2 * N_JOINTS, dtype=float).reshape(1, N_JOINTS, 2)
    box = [[90.0, 90.0, 20.0, 30.0]]
    seq = [{"gt_ids": [1], "gt": pose, "head_boxes": box, "pr_ids": [5], "pr": pose.copy()},
           {"gt_ids": [1], "gt": pose, "head_boxes": box, "pr_ids": [], "pr": np.zeros((0, N_JOINTS, 2))}]
    ours, kit = pose_hota(pose_frames(seq)), kit_eval_sequence(kit_data(seq))
    np.testing.assert_array_equal(kit["HOTA_FN"][:, :N_JOINTS], 2)
    np.testing.assert_array_equal(np.asarray(ours.fn)[..., :N_JOINTS], 1)
    assert kit["DetA"][:, :N_JOINTS] == pytest.approx(1 / 3) and ours.summary()["DetA"] == pytest.approx(0.5)
