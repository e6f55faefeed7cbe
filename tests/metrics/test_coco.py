"""COCO keypoint AP/AR: parity with pycocotools 2.0.11 on all ten numbers (1e-12), OKS bit for bit, and errors."""

from __future__ import annotations

import contextlib
import copy
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.core.errors import DatasetError, MetricError
from bench.io.coco_json import (load_coco_keypoint_results, load_coco_keypoints_gt, parse_coco_keypoint_results,
                                parse_coco_keypoints_gt)
from bench.metrics.coco import (COCO_KEYPOINT_METRICS, COCO_SIGMAS, CocoKeypointDetections, compute_oks,
                                evaluate_keypoints)
from bench.report.score import SCORERS, format_text

pycocotools = pytest.importorskip("pycocotools")
from pycocotools.coco import COCO  # noqa: E402
from pycocotools.cocoeval import COCOeval  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "datasets" / "samples" / "coco" / "test_coco.json"
TOL = 1e-12


# --------------------------------------------------------------------------- reference and helpers

def _pycoco_eval(gt: dict, res: list[dict], sigmas: np.ndarray | None = None) -> tuple[COCOeval, str]:
    """pycocotools on in-memory dicts (deep-copied: loadRes and _prepare mutate them), its prints captured."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        g = COCO()
        g.dataset = copy.deepcopy(gt)
        g.createIndex()
        d = g.loadRes(copy.deepcopy(res))
        e = COCOeval(g, d, "keypoints")
        if sigmas is not None:
            e.params.kpt_oks_sigmas = np.asarray(sigmas, dtype=float)
        e.evaluate()
        e.accumulate()
        e.summarize()
    return e, out.getvalue()


def _ours(gt: dict, res: list[dict], **kw) -> np.ndarray:
    g = parse_coco_keypoints_gt(gt)
    return evaluate_keypoints(g, parse_coco_keypoint_results(res, g), **kw).as_array()


def _assert_parity(gt: dict, res: list[dict], sigmas: np.ndarray | None = None) -> np.ndarray:
    ref, _ = _pycoco_eval(gt, res, sigmas)
    ours = _ours(gt, res, sigmas=sigmas)
    np.testing.assert_allclose(ours, ref.stats, rtol=0, atol=TOL)
    return ours


@pytest.fixture(scope="module")
def sample() -> dict:
    return json.loads(SAMPLE.read_text())


def _gt_as_results(gt: dict, rng: np.random.Generator, noise: float = 0.0, *, drop: float = 0.0,
                   copies: int = 1, fp_per_image: int = 0, scores: str = "random") -> list[dict]:
    res = []
    for a in gt["annotations"]:
        if a["iscrowd"] or a["num_keypoints"] == 0 or rng.random() < drop:
            continue
        for _ in range(copies):
            kp = np.array(a["keypoints"], dtype=float).reshape(-1, 3)
            kp[:, :2] += rng.normal(0.0, noise, (len(kp), 2))
            kp[:, 2] = 1.0
            s = 1.0 if scores == "ones" else float(np.round(rng.random(), 2 if scores == "ties" else 12))
            res.append({"image_id": a["image_id"], "category_id": a["category_id"],
                        "keypoints": kp.ravel().tolist(), "score": s})
    for img in gt["images"]:
        for _ in range(fp_per_image):
            kp = np.c_[rng.uniform(0, img.get("width", 640), 17), rng.uniform(0, img.get("height", 480), 17),
                       np.ones(17)]
            res.append({"image_id": img["id"], "category_id": 1, "keypoints": kp.ravel().tolist(),
                        "score": float(rng.random())})
    return res


# --------------------------------------------------------------------------- the real COCO sample

@pytest.mark.parametrize("case", [
    dict(noise=0.0, scores="ones"), dict(noise=1.0), dict(noise=3.0), dict(noise=8.0), dict(noise=20.0),
    dict(noise=40.0), dict(noise=4.0, drop=0.4), dict(noise=4.0, fp_per_image=3), dict(noise=6.0, scores="ties"),
    dict(noise=5.0, copies=8, fp_per_image=2), dict(noise=2.0, copies=3, drop=0.3, fp_per_image=25),
])
def test_sample_parity(sample: dict, case: dict) -> None:
    rng = np.random.default_rng(hash(json.dumps(case, sort_keys=True)) % 2**32)
    _assert_parity(sample, _gt_as_results(sample, rng, **case))


def test_sample_shuffled_scores(sample: dict) -> None:
    rng = np.random.default_rng(7)
    res = _gt_as_results(sample, rng, noise=3.0)
    perm = rng.permutation([r["score"] for r in res])
    for r, s in zip(res, perm):
        r["score"] = float(s)
    _assert_parity(sample, res)


def test_sample_perfect_predictions_score_one(sample: dict) -> None:
    stats = _assert_parity(sample, _gt_as_results(sample, np.random.default_rng(0)))
    assert stats[0] == pytest.approx(1.0)


def test_sample_oks_bit_identical(sample: dict) -> None:
    res = _gt_as_results(sample, np.random.default_rng(3), noise=6.0, copies=2)
    e, _ = _pycoco_eval(sample, res)
    for img in sample["images"]:
        gts = [a for a in sample["annotations"] if a["image_id"] == img["id"]]
        dts = [r for r in res if r["image_id"] == img["id"]]
        dts = [dts[i] for i in np.argsort([-d["score"] for d in dts], kind="mergesort")][:20]
        ours = compute_oks(np.array([d["keypoints"] for d in dts]).reshape(len(dts), 17, 3),
                           np.array([g["keypoints"] for g in gts], float).reshape(len(gts), 17, 3),
                           np.array([g["area"] for g in gts]), np.array([g["bbox"] for g in gts]))
        assert np.array_equal(ours, e.ious[img["id"], 1])


# --------------------------------------------------------------------------- seeded random cases

def _random_case(seed: int, k: int = 17) -> tuple[dict, list[dict]]:
    """A small GT + results pair exercising crowds, v in {0,1,2}, empty images, >20 dets, ties, num_keypoints 0."""
    rng = np.random.default_rng(seed)
    n_img = int(rng.integers(1, 6))
    img_ids = rng.choice(1000, n_img, replace=False) + 1
    images = [{"id": int(i), "width": 640, "height": 480} for i in img_ids]
    anns, res = [], []
    next_id = 0 if rng.random() < 0.1 else 1       # id 0 exercises pycocotools' "dtm == 0" quirk
    tie_scores = rng.random() < 0.3
    with_bbox = rng.random() < 0.2
    for img in images:
        n_gt = int(rng.choice([0, 1, 2, 3, 5, 8], p=[.15, .25, .2, .2, .12, .08]))
        for _ in range(n_gt):
            side = float(np.exp(rng.uniform(np.log(15), np.log(220))))
            x0, y0 = rng.uniform(0, 400), rng.uniform(0, 300)
            xy = np.c_[x0 + rng.uniform(0, side, k), y0 + rng.uniform(0, side * 1.5, k)]
            v = rng.choice([0, 1, 2], k, p=rng.dirichlet([1, 1, 2]))
            if rng.random() < 0.1:
                v[:] = 0
            xy[v == 0] = 0.0 if rng.random() < 0.7 else xy[v == 0]
            num_kp = int((v > 0).sum())
            if rng.random() < 0.05:
                num_kp = int(rng.integers(0, k + 1))   # inconsistent field: pycocotools trusts it
            crowd = int(rng.random() < 0.08)
            area = float(side * side * 1.5 * rng.uniform(0.4, 0.8))
            anns.append({"id": next_id, "image_id": img["id"], "category_id": 1, "iscrowd": crowd,
                         "num_keypoints": num_kp, "area": area, "bbox": [x0, y0, side, side * 1.5],
                         "keypoints": np.c_[xy, v].ravel().tolist(),
                         **({"ignore": 1} if rng.random() < 0.1 else {})})   # has no effect in pycocotools
            next_id += int(rng.integers(1, 4))
        gts = [a for a in anns if a["image_id"] == img["id"]]
        n_det = int(rng.choice([0, 1, 3, 6, 24], p=[.2, .25, .3, .15, .1]))
        for _ in range(n_det):
            if gts and rng.random() < 0.8:
                g = gts[int(rng.integers(len(gts)))]
                kp = np.array(g["keypoints"], float).reshape(k, 3)
                base = kp[:, :2].copy()
                base[kp[:, 2] == 0] = rng.uniform(g["bbox"][0], g["bbox"][0] + g["bbox"][2], ((kp[:, 2] == 0).sum(), 1))
                xy = base + rng.normal(0, rng.uniform(0, 0.1) * np.sqrt(g["area"]), (k, 2))
            else:
                xy = np.c_[rng.uniform(0, 640, k), rng.uniform(0, 480, k)]
            score = float(np.round(rng.random(), 1)) if tie_scores else float(rng.random())
            det = {"image_id": img["id"], "category_id": 1, "score": score,
                   "keypoints": np.c_[xy, rng.random(k)].ravel().tolist()}
            if with_bbox:
                lo, hi = xy.min(0), xy.max(0)
                det["bbox"] = [float(lo[0]), float(lo[1]), float(hi[0] - lo[0]) * 0.9, float(hi[1] - lo[1])]
            res.append(det)
    if not res:   # pycocotools' loadRes cannot take an empty list
        res.append({"image_id": images[0]["id"], "category_id": 1, "score": 0.5,
                    "keypoints": np.c_[rng.uniform(0, 640, k), rng.uniform(0, 480, k), np.ones(k)].ravel().tolist(),
                    **({"bbox": [1.0, 1.0, 50.0, 80.0]} if with_bbox else {})})
    cats = [{"id": 1, "name": "person", "keypoints": [f"kp{i}" for i in range(k)]}]
    return {"images": images, "annotations": anns, "categories": cats}, res


@pytest.mark.parametrize("seed", range(240))
def test_random_parity(seed: int) -> None:
    _assert_parity(*_random_case(seed))


@pytest.mark.parametrize("seed", range(12))
def test_custom_sigmas_parity(seed: int) -> None:
    sigmas = np.array([0.025, 0.05, 0.08, 0.1, 0.107])
    gt, res = _random_case(10_000 + seed, k=5)
    _assert_parity(gt, res, sigmas=sigmas)


def test_wholebody_size_skeleton_bit_identical_oks() -> None:
    # K > 128 takes the recursive branch of numpy's pairwise sum (COCO-WholeBody has 133 keypoints).
    rng = np.random.default_rng(5)
    k = 133
    g = np.c_[rng.uniform(0, 100, (3 * k, 2)), rng.integers(0, 3, 3 * k)].reshape(3, k, 3)
    d = rng.uniform(0, 100, (4, k, 3))
    sig = rng.uniform(0.01, 0.1, k)
    areas = np.array([900.0, 4000.0, 12000.0])
    ours = compute_oks(d, g, areas, np.ones((3, 4)), sigmas=sig)
    var = (sig * 2) ** 2
    for j in range(3):
        vg = g[j, :, 2]
        for i in range(4):
            dx, dy = d[i, :, 0] - g[j, :, 0], d[i, :, 1] - g[j, :, 1]
            e = (dx ** 2 + dy ** 2) / var / (areas[j] + np.spacing(1)) / 2
            e = e[vg > 0]
            assert ours[i, j] == np.sum(np.exp(-e)) / e.shape[0]


def test_use_area_false_matches_faster_coco_eval() -> None:
    fce = pytest.importorskip("faster_coco_eval")
    gt, res = _random_case(77)
    ref = fce.COCOeval_faster(fce.COCO(copy.deepcopy(gt)), fce.COCO(copy.deepcopy(gt)).loadRes(copy.deepcopy(res)),
                              "keypoints", print_function=lambda *a, **k: None, use_area=False)
    ref.evaluate()
    ref.accumulate()
    ref.summarize()
    np.testing.assert_allclose(_ours(gt, res, use_area=False), ref.stats[:10], rtol=0, atol=TOL)
    assert not np.allclose(_ours(gt, res, use_area=False), _ours(gt, res))


def test_equal_oks_goes_to_the_later_gt(sample: dict) -> None:
    # Two identical GTs: pycocotools' scan keeps the *last* of equal OKS. The first has id 0, which pycocotools
    # scores as "unmatched" (dtm == 0), so taking the wrong one turns the true positive into a false positive.
    a = copy.deepcopy(next(x for x in sample["annotations"] if x["num_keypoints"] > 10))
    gt = {"images": [{"id": a["image_id"]}], "categories": sample["categories"],
          "annotations": [{**a, "id": 0}, {**a, "id": 9}]}
    res = _gt_as_results(gt, np.random.default_rng(2), noise=2.0)
    stats = _assert_parity(gt, res[:1])
    assert stats[1] == pytest.approx(0.5, abs=0.01)     # one of two GTs found at OKS 0.5, precision 1


# --------------------------------------------------------------------------- behaviour beyond pycocotools

def test_no_detections_and_no_gt() -> None:
    gt, _ = _random_case(3)
    g = parse_coco_keypoints_gt(gt)
    stats = evaluate_keypoints(g, parse_coco_keypoint_results([], g))
    assert stats.AP == 0.0 and stats.AR == 0.0
    empty = parse_coco_keypoints_gt({**gt, "annotations": []})
    assert evaluate_keypoints(empty, parse_coco_keypoint_results([], empty)).as_array().tolist() == [-1.0] * 10


def test_non_finite_detection_keypoints_are_misses() -> None:
    g = np.array([[[10.0, 10.0, 2], [20.0, 20.0, 2], [30.0, 30.0, 1]]])
    d = g[:, :, :2].copy()
    d_nan = d.copy()
    d_nan[0, 1] = [np.nan, np.inf]
    sig = np.array([0.05, 0.05, 0.05])
    full = compute_oks(d, g, np.array([500.0]), sigmas=sig)
    assert full[0, 0] == 1.0
    assert compute_oks(d_nan, g, np.array([500.0]), sigmas=sig)[0, 0] == pytest.approx(2 / 3)
    dets = CocoKeypointDetections(image_id=np.array([1]), keypoints=np.full((1, 3, 2), np.nan), score=np.array([1.0]))
    assert dets.area[0] == 0.0


def test_metric_entries() -> None:
    names = [m.name for m in COCO_KEYPOINT_METRICS]
    assert names == ["oks_ap", "oks_ap50", "oks_ap75", "oks_apm", "oks_apl", "oks_ar", "oks_ar50", "oks_ar75",
                     "oks_arm", "oks_arl"]
    gt, res = _random_case(4)
    g = parse_coco_keypoints_gt(gt)
    d = parse_coco_keypoint_results(res, g)
    assert COCO_KEYPOINT_METRICS[0].fn(g, d) == evaluate_keypoints(g, d).AP


# --------------------------------------------------------------------------- files, scorer, text

def test_scorer_and_summary_text(tmp_path: Path, sample: dict) -> None:
    res = _gt_as_results(sample, np.random.default_rng(11), noise=5.0, fp_per_image=1)
    res_path = tmp_path / "res.json"
    res_path.write_text(json.dumps(res))
    stats = SCORERS["coco-keypoints"](SAMPLE, res_path)
    ref, printed = _pycoco_eval(sample, res)
    assert list(stats) == ["AP", "AP50", "AP75", "APm", "APl", "AR", "AR50", "AR75", "ARm", "ARl"]
    np.testing.assert_allclose(list(stats.values()), ref.stats, rtol=0, atol=TOL)
    summary = [ln for ln in printed.splitlines() if ln.startswith(" Average")]
    assert format_text(stats).splitlines() == summary


def test_score_module_entry(tmp_path: Path, sample: dict) -> None:
    res_path = tmp_path / "res.json"
    res_path.write_text(json.dumps(_gt_as_results(sample, np.random.default_rng(1), noise=3.0)))
    out = subprocess.run([sys.executable, "-m", "bench.report.score", "coco-keypoints", str(SAMPLE), str(res_path), "--json"],
                         capture_output=True, text=True, cwd=ROOT, check=True)
    assert set(json.loads(out.stdout)) == {"AP", "AP50", "AP75", "APm", "APl", "AR", "AR50", "AR75", "ARm", "ARl"}
    missing = str(tmp_path / "no.json")
    bad = subprocess.run([sys.executable, "-m", "bench.report.score", "coco-keypoints", str(SAMPLE), missing],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "no.json" in bad.stderr


# --------------------------------------------------------------------------- errors

def _write(tmp_path: Path, obj: object, name: str = "f.json") -> Path:
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj, indent=1))
    return p


def test_invalid_json_names_the_line(tmp_path: Path) -> None:
    p = _write(tmp_path, '{\n "images": [],\n "annotations": [,]\n}')
    with pytest.raises(DatasetError, match=r"f\.json:3: invalid JSON") as err:
        load_coco_keypoints_gt(p)
    assert err.value.line == 3


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"nope\.json: cannot read"):
        load_coco_keypoints_gt(tmp_path / "nope.json")


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d["annotations"][2].pop("keypoints"), r"annotation 2 \(id \d+\): missing key 'keypoints'"),
    (lambda d: d["annotations"][1].pop("iscrowd"), r"annotation 1 \(id \d+\): missing key 'iscrowd'"),
    (lambda d: d["annotations"][0]["keypoints"].pop(), r"annotation 0 \(id \d+\): keypoints expected 51 numbers"),
    (lambda d: d["annotations"][3]["keypoints"].__setitem__(4, "a"),
     r"annotation 3 .*keypoints\[4\] expected a number, found \"a\""),
    (lambda d: d["annotations"][3]["keypoints"].__setitem__(4, None), r"keypoints\[4\] expected a number, found null"),
    (lambda d: d["annotations"][0].__setitem__("bbox", [1, 2, 3]), r"annotation 0 .*bbox expected 4 numbers, found 3"),
    (lambda d: d["annotations"][0].__setitem__("image_id", 5), r"image_id 5 is not in 'images'"),
    (lambda d: d["annotations"][0].__setitem__("id", "x"), r"annotation 0 \(id x\): id expected an integer"),
    (lambda d: d["annotations"][0]["keypoints"].__setitem__(0, float("nan")), r"expected finite keypoints"),
    (lambda d: d.pop("images"), r"expected a top-level 'images' list"),
    (lambda d: d["categories"].append({"id": 2}), r"expected exactly one category"),
])
def test_gt_errors(tmp_path: Path, sample: dict, mutate, match: str) -> None:
    d = copy.deepcopy(sample)
    mutate(d)
    with pytest.raises(DatasetError, match=match):
        load_coco_keypoints_gt(_write(tmp_path, d))


@pytest.mark.parametrize("mutate, match", [
    (lambda r: r[1].__setitem__("image_id", 999), r"detection 1: image_id 999 is not an image of the ground truth"),
    (lambda r: r[0].pop("score"), r"detection 0: missing key 'score'"),
    (lambda r: r[2].__setitem__("keypoints", r[2]["keypoints"][:-3]), r"detection 2: keypoints expected 51 numbers"),
    (lambda r: r[2].__setitem__("score", "high"), r"detection 2: score expected a number, found \"high\""),
    (lambda r: r[0].__setitem__("segmentation", []), r"'segmentation' but no 'bbox'"),
    (lambda r: r.__setitem__(0, [1, 2]), r"detection 0: expected a JSON object"),
])
def test_results_errors(tmp_path: Path, sample: dict, mutate, match: str) -> None:
    res = _gt_as_results(sample, np.random.default_rng(0), noise=2.0)
    mutate(res)
    gt = load_coco_keypoints_gt(SAMPLE)
    with pytest.raises(DatasetError, match=match):
        load_coco_keypoint_results(_write(tmp_path, res), gt)


def test_results_not_a_list(tmp_path: Path, sample: dict) -> None:
    gt = load_coco_keypoints_gt(SAMPLE)
    with pytest.raises(DatasetError, match=r"expected a JSON list of detections.*ground-truth file"):
        load_coco_keypoint_results(SAMPLE, gt)


def test_nan_detection_keypoints_load(tmp_path: Path, sample: dict) -> None:
    res = _gt_as_results(sample, np.random.default_rng(0), noise=2.0)
    res[0]["keypoints"][0] = float("nan")
    res[1]["keypoints"][4] = float("inf")
    gt = load_coco_keypoints_gt(SAMPLE)
    stats = evaluate_keypoints(gt, load_coco_keypoint_results(_write(tmp_path, res), gt))
    assert np.isfinite(stats.as_array()).all()


def test_metric_errors(sample: dict) -> None:
    g = parse_coco_keypoints_gt(sample)
    d = parse_coco_keypoint_results(_gt_as_results(sample, np.random.default_rng(0)), g)
    with pytest.raises(MetricError, match=r"expected 17 OKS sigmas .* got shape \(5,\)"):
        evaluate_keypoints(g, d, sigmas=np.ones(5))
    with pytest.raises(MetricError, match=r"OKS sigmas must be finite and positive"):
        evaluate_keypoints(g, d, sigmas=np.r_[COCO_SIGMAS[:-1], 0.0])
    gt5, res5 = _random_case(1, k=5)
    g5 = parse_coco_keypoints_gt(gt5)
    with pytest.raises(MetricError, match=r"5 keypoints; the default COCO sigmas are for 17"):
        evaluate_keypoints(g5, parse_coco_keypoint_results(res5, g5))
    with pytest.raises(MetricError, match=r"detections have 5 keypoints, ground truth has 17"):
        evaluate_keypoints(g, parse_coco_keypoint_results(res5, g5))
    no_area = copy.deepcopy(sample)
    del no_area["annotations"][4]["area"]
    g_na = parse_coco_keypoints_gt(no_area)
    with pytest.raises(MetricError, match=r"annotation 4 \(id \d+\) has no area.*use_area=False"):
        evaluate_keypoints(g_na, d)
    assert np.isfinite(evaluate_keypoints(g_na, d, use_area=False).as_array()).all()
    with pytest.raises(MetricError, match=r"max_dets must be a positive integer"):
        evaluate_keypoints(g, d, max_dets=0)
