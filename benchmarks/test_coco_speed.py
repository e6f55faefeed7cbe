"""COCO keypoint evaluation speed: bench.metrics.coco vs pycocotools 2.0.11 vs faster-coco-eval 1.8.0.

A seeded synthetic set of 5,000 images x 3 persons (15,000 GT, about 17,500 detections: every person detected
with noise, a false positive on every other image). All three libraries must give the same ten numbers.

(a) evaluation after loading: ``evaluate_keypoints`` vs ``COCOeval.evaluate() + accumulate()`` of each library.
(b) the whole command ``python -m bench.report.score coco-keypoints GT RES`` vs a whole pycocotools script
    (COCO(gt), loadRes, evaluate, accumulate, summarize), both as subprocesses.

(c) how the cost grows: ``evaluate_keypoints`` on 500, 5,000 and 50,000 images of the same kind (in-process),
    and the whole command on 500 and 5,000 images.

Run: ``.venv/bin/python -m pytest benchmarks/test_coco_speed.py --benchmark-only -s``. Ratios are printed and stated
through the ``perf`` fixture; the goals are >= 20x (pycocotools), >= 5x (faster-coco-eval), >= 10x (command).
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.io.coco_json import load_coco_keypoint_results, load_coco_keypoints_gt
from bench.metrics.coco import evaluate_keypoints

pytest.importorskip("pycocotools")
fce = pytest.importorskip("faster_coco_eval")
from pycocotools.coco import COCO  # noqa: E402
from pycocotools.cocoeval import COCOeval  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
N_IMAGES, PERSONS = 5000, 3

PYCOCO_SCRIPT = """
import sys
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval
gt = COCO(sys.argv[1])
dt = gt.loadRes(sys.argv[2])
e = COCOeval(gt, dt, "keypoints")
e.evaluate(); e.accumulate(); e.summarize()
"""


def _synthetic(seed: int = 0, n_images: int = N_IMAGES) -> tuple[dict, list[dict]]:
    rng = np.random.default_rng(seed)
    images, anns, res = [], [], []
    sig = np.array([.26, .25, .25, .35, .35, .79, .79, .72, .72, .62, .62, 1.07, 1.07, .87, .87, .89, .89]) / 10
    for i in range(n_images):
        img_id = i + 1
        images.append({"id": img_id, "width": 640, "height": 480, "file_name": f"{img_id:012d}.jpg"})
        for _ in range(PERSONS):
            w = float(np.exp(rng.uniform(np.log(30), np.log(250))))
            h = 1.6 * w
            x0, y0 = rng.uniform(0, 640 - w), rng.uniform(0, 480)
            xy = np.c_[x0 + rng.uniform(0, w, 17), y0 + rng.uniform(0, h, 17)]
            v = rng.choice([0, 1, 2], 17, p=[.2, .2, .6])
            xy[v == 0] = 0
            area = w * h * rng.uniform(0.45, 0.65)
            anns.append({"id": len(anns) + 1, "image_id": img_id, "category_id": 1, "iscrowd": 0,
                         "num_keypoints": int((v > 0).sum()), "area": round(area, 4),
                         "bbox": [round(x0, 2), round(y0, 2), round(w, 2), round(h, 2)],
                         "segmentation": [[x0, y0, x0 + w, y0, x0 + w, y0 + h, x0, y0 + h]],
                         "keypoints": np.c_[np.round(xy, 1), v].ravel().tolist()})
            # A detection of this person: noise of about one OKS "sigma", so OKS spreads over the thresholds.
            d = np.where(v[:, None] > 0, xy, np.c_[x0 + rng.uniform(0, w, 17), y0 + rng.uniform(0, h, 17)])
            d = d + rng.normal(0, 1, (17, 2)) * (2 * sig[:, None]) * np.sqrt(area) * rng.uniform(0.05, 0.6)
            res.append({"image_id": img_id, "category_id": 1, "score": round(float(rng.random()), 4),
                        "keypoints": np.c_[np.round(d, 2), np.ones(17)].ravel().tolist()})
        if i % 2 == 0:
            d = np.c_[rng.uniform(0, 640, 17), rng.uniform(0, 480, 17)]
            res.append({"image_id": img_id, "category_id": 1, "score": round(float(rng.random()), 4),
                        "keypoints": np.c_[np.round(d, 2), np.ones(17)].ravel().tolist()})
    cats = [{"id": 1, "name": "person", "supercategory": "person",
             "keypoints": [f"kp{j}" for j in range(17)], "skeleton": []}]
    return {"images": images, "annotations": anns, "categories": cats}, res


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("coco_speed")
    gt, res = _synthetic()
    (d / "gt.json").write_text(json.dumps(gt))
    (d / "res.json").write_text(json.dumps(res))
    return d / "gt.json", d / "res.json"


def _quiet(fn):
    with contextlib.redirect_stdout(io.StringIO()):
        return fn()


def _pycoco_objects(gt_path: Path, res_path: Path):
    def load():
        g = COCO(str(gt_path))
        return g, g.loadRes(str(res_path))
    return _quiet(load)


def _fce_objects(gt_path: Path, res_path: Path):
    g = fce.COCO(str(gt_path))
    return g, g.loadRes(str(res_path))


def _run_pycoco(g, d) -> COCOeval:
    e = COCOeval(g, d, "keypoints")
    _quiet(lambda: (e.evaluate(), e.accumulate()))
    return e


def _run_fce(g, d):
    e = fce.COCOeval_faster(g, d, "keypoints", print_function=lambda *a, **k: None)
    e.evaluate()
    e.accumulate()
    return e


def test_evaluation_speed(benchmark, perf, best_of, files: tuple[Path, Path]) -> None:
    gt_path, res_path = files
    gt = load_coco_keypoints_gt(gt_path)
    dets = load_coco_keypoint_results(res_path, gt)
    pg, pd = _pycoco_objects(gt_path, res_path)
    fg, fd = _fce_objects(gt_path, res_path)

    # Same ten numbers from all three.
    ours = evaluate_keypoints(gt, dets).as_array()
    ref = _run_pycoco(pg, pd)
    _quiet(ref.summarize)
    ref_f = _run_fce(fg, fd)
    ref_f.summarize()
    np.testing.assert_allclose(ours, ref.stats, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours, ref_f.stats[:10], rtol=0, atol=1e-12)
    assert 0.2 < ours[0] < 0.9, "the synthetic set should spread OKS over the thresholds"

    t_pycoco = best_of(lambda: _run_pycoco(pg, pd), 2)
    t_fce = best_of(lambda: _run_fce(fg, fd), 5)
    benchmark.pedantic(evaluate_keypoints, args=(gt, dets), rounds=15, iterations=1, warmup_rounds=1)
    if benchmark.stats is None:   # --benchmark-disable: parity checked above, nothing timed
        return
    t_ours = benchmark.stats.stats.min
    r_py, r_fce = t_pycoco / t_ours, t_fce / t_ours
    benchmark.extra_info.update(t_ours_s=t_ours, t_pycocotools_s=t_pycoco, t_faster_coco_eval_s=t_fce,
                                ratio_pycocotools=r_py, ratio_faster_coco_eval=r_fce)
    print(f"\nevaluation of {N_IMAGES} images x {PERSONS} persons, {len(dets.score)} detections (best of runs):"
          f"\n  bench.metrics.coco       {t_ours * 1e3:8.1f} ms"
          f"\n  pycocotools 2.0.11       {t_pycoco * 1e3:8.1f} ms   ratio {r_py:6.1f}x (goal >= 20x)"
          f"\n  faster-coco-eval 1.8.0   {t_fce * 1e3:8.1f} ms   ratio {r_fce:6.1f}x (goal >= 5x)")
    what = f"`evaluate_keypoints`, {N_IMAGES:,} images x {PERSONS} persons ({len(dets.score):,} detections), in-process"
    perf.figure("scoring.coco_vs_pycocotools", r_py, unit="x", goal=20.0, floor=10.0, section="scoring",
                what=what, reference=f"pycocotools 2.0.11 evaluate()+accumulate(): {t_pycoco * 1e3:,.0f} ms",
                detail={"ours_ms": t_ours * 1e3})
    perf.figure("scoring.coco_vs_faster_coco_eval", r_fce, unit="x", goal=5.0, floor=2.5, section="scoring",
                what=what, reference=f"faster-coco-eval 1.8.0 evaluate()+accumulate(): {t_fce * 1e3:,.0f} ms",
                detail={"ours_ms": t_ours * 1e3})


def test_whole_command_speed(benchmark, perf, best_of, files: tuple[Path, Path], tmp_path: Path) -> None:
    gt_path, res_path = files
    script = tmp_path / "pycoco_score.py"
    script.write_text(PYCOCO_SCRIPT)
    ours_cmd = [sys.executable, "-m", "bench.report.score", "coco-keypoints", str(gt_path), str(res_path)]
    ref_cmd = [sys.executable, str(script), str(gt_path), str(res_path)]

    def run(cmd: list[str]) -> str:
        return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout

    ours_out = run(ours_cmd)
    ref_lines = [ln for ln in run(ref_cmd).splitlines() if ln.startswith(" Average")]
    assert ours_out.splitlines() == ref_lines
    t_ref = best_of(lambda: run(ref_cmd), 2)
    benchmark.pedantic(run, args=(ours_cmd,), rounds=5, iterations=1, warmup_rounds=1)
    if benchmark.stats is None:   # --benchmark-disable: parity checked above, nothing timed
        return
    t_ours = benchmark.stats.stats.min
    ratio = t_ref / t_ours
    benchmark.extra_info.update(t_ours_s=t_ours, t_pycocotools_script_s=t_ref, ratio=ratio)
    print(f"\nwhole command (load + evaluate + summary, subprocess, best of runs):"
          f"\n  python -m bench.report.score    {t_ours * 1e3:8.1f} ms"
          f"\n  pycocotools script       {t_ref * 1e3:8.1f} ms   ratio {ratio:6.1f}x (goal >= 10x)")
    perf.figure("scoring.coco_command_vs_pycocotools", ratio, unit="x", goal=10.0, floor=4.0, section="scoring",
                what=f"the whole `bench score coco-keypoints` command (start-up, load, evaluate, summary), "
                     f"{N_IMAGES:,} images, subprocess",
                reference=f"a pycocotools script (load, evaluate, accumulate, summarize): {t_ref * 1e3:,.0f} ms",
                detail={"ours_ms": t_ours * 1e3})


def test_growth(benchmark, perf, best_of, tmp_path: Path) -> None:
    """Time against size: evaluation in-process for 500 / 5,000 / 50,000 images, the whole command for 500 and
    5,000 (same synthetic kind as above, each size seeded on its own)."""
    sizes, eval_s, cmd_sizes, cmd_s = (500, 5000, 50000), [], (500, 5000), []
    for n in sizes:
        gt_json, res_json = _synthetic(seed=n, n_images=n)
        gt_path, res_path = tmp_path / f"gt{n}.json", tmp_path / f"res{n}.json"
        gt_path.write_text(json.dumps(gt_json))
        res_path.write_text(json.dumps(res_json))
        gt = load_coco_keypoints_gt(gt_path)
        dets = load_coco_keypoint_results(res_path, gt)
        eval_s.append(best_of(lambda: evaluate_keypoints(gt, dets), 3))
        if n in cmd_sizes:
            cmd = [sys.executable, "-m", "bench.report.score", "coco-keypoints", str(gt_path), str(res_path)]
            cmd_s.append(best_of(lambda: subprocess.run(cmd, cwd=ROOT, capture_output=True, check=True), 3))
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)     # timed above, best of 3 each
    if benchmark.stats is None:
        return
    perf.table("scoring.coco_growth", what="`evaluate_keypoints` (in-process) time against size", size="images",
               sizes=sizes, seconds=eval_s, section="scoring")
    perf.table("scoring.coco_command_growth", what="the whole `bench score coco-keypoints` command against size "
               "(includes about 0.2 s of interpreter and import start-up)", size="images", sizes=cmd_sizes,
               seconds=cmd_s, section="scoring", growth="linear plus a constant start-up")
