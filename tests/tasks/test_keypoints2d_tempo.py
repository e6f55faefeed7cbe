"""keypoints2d per tempo (paper 000 Table 3): ``oks_ap[slow]`` etc. equal the metric over that subset alone."""

from __future__ import annotations

import contextlib
import copy
import io
import json
from dataclasses import replace

import numpy as np
import pytest

from bench.datasets.registry import datasets
from bench.tasks.keypoints2d import GROUP_METRICS, Keypoints2DProtocol, Keypoints2DTask
from bench.core.types import Prediction

FAST = {"bootstrap_resamples": 50, "oks_bootstrap_resamples": 20, "perturbations": ()}


def _task(**kw) -> Keypoints2DTask:
    return Keypoints2DTask(Keypoints2DProtocol(**{**FAST, **kw}))


def _by_name(values):
    return {m.name: m for m in values}


def _noisy_predictions(episodes, seed=0, sd=4.0, drop=0.1):
    """GT + Gaussian pixel noise, a share of persons missed, random person scores."""
    rng = np.random.default_rng(seed)
    out = []
    for ep in episodes:
        j = np.array(ep.joints2d, dtype=float)                       # (T, P, 17, 3)
        j[j[..., 2] <= 0] = np.nan
        j[..., :2] += rng.normal(0.0, sd, j[..., :2].shape)
        j[..., 2] = rng.uniform(0.2, 1.0, j.shape[:3])
        j[rng.random(j.shape[:2]) < drop] = np.nan                   # missed persons
        out.append(Prediction(ep.id, joints2d=j, scores=rng.uniform(0.1, 1.0, j.shape[:2])))
    return out


@pytest.fixture(scope="module")
def dance():
    """Two slow and two fast dance-sim videos (the shortest of each), their dataset root, noisy predictions."""
    ds = datasets.get("dance-sim")()
    eps = ds.episodes()
    pick = []
    for tempo in ("slow", "fast"):
        pick += sorted((e for e in eps if e.labels["tempo"] == tempo), key=lambda e: (e.num_frames, e.id))[:2]
    return ds, pick, _noisy_predictions(pick)


def _pycocotools_ap(ds, episodes, preds) -> float:
    """pycocotools' COCOeval AP on the annotation file, restricted to the images of ``episodes``."""
    pytest.importorskip("pycocotools")
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    gt = json.loads((ds.root / "annotations" / episodes[0].meta["annotation_file"]).read_text())
    res, img_ids = [], []
    for ep, pr in zip(episodes, preds):
        ids = np.asarray(ep.meta["image_ids"])
        img_ids += ids.tolist()
        for t in range(ep.num_frames):
            for p in range(pr.joints2d.shape[1]):
                xy = pr.joints2d[t, p, :, :2]
                if not np.isfinite(xy).any():
                    continue
                kp = np.concatenate([np.nan_to_num(xy, nan=0.0), np.ones((17, 1))], axis=1)
                res.append({"image_id": int(ids[t]), "category_id": 1, "keypoints": kp.ravel().tolist(),
                            "score": float(pr.scores[t, p])})
    with contextlib.redirect_stdout(io.StringIO()):
        g = COCO()
        g.dataset = copy.deepcopy(gt)
        g.createIndex()
        e = COCOeval(g, g.loadRes(res), "keypoints")
        e.params.imgIds = sorted(img_ids)
        e.evaluate()
        e.accumulate()
        e.summarize()
    return float(e.stats[0])


def test_per_tempo_values_equal_the_metrics_over_each_subset(dance):
    ds, eps, preds = dance
    task = _task()
    m = _by_name(task.score(eps, preds, 3))
    for tempo in ("slow", "fast"):
        sub = [i for i, e in enumerate(eps) if e.labels["tempo"] == tempo]
        alone = _by_name(task.score([eps[i] for i in sub], [preds[i] for i in sub], 3))
        for name in GROUP_METRICS:
            if name not in alone:
                assert f"{name}[{tempo}]" not in m      # pckh@0.5: COCO-17 has no head size
                continue
            got = m[f"{name}[{tempo}]"]
            assert got.value == pytest.approx(alone[name].value, abs=1e-12), (name, tempo)
            assert got.n == len(sub) == 2 and got.unit == alone[name].unit
            assert got.direction == alone[name].direction and got.unit_of_analysis == "video"
            assert got.ci_low is not None and got.ci_low <= got.value + 1e-12 <= got.ci_high + 2e-12
            assert f"labels['tempo'] == '{tempo}'" in got.protocol
            assert got.protocol.startswith(alone[name].protocol)
        # COCO eval over that tempo's images alone, by pycocotools itself
        ap = _pycocotools_ap(ds, [eps[i] for i in sub], [preds[i] for i in sub])
        assert m[f"oks_ap[{tempo}]"].value == pytest.approx(ap, abs=1e-12)
    assert 0.0 < m["oks_ap[slow]"].value < 1.0 and {"kp_accuracy[fast]", "kp_f[slow]"} <= set(m)
    # the overall numbers stay the pycocotools numbers over all images
    assert m["oks_ap"].value == pytest.approx(_pycocotools_ap(ds, eps, preds), abs=1e-12)
    assert m["oks_ap"].n == 4


def test_unsuffixed_metrics_are_unchanged_by_the_tempo_labels(dance):
    _, eps, preds = dance
    task = _task()
    with_tempo = task.score(eps, preds, 1)
    without = task.score([replace(e, labels={k: v for k, v in e.labels.items() if k != "tempo"}) for e in eps],
                         preds, 1)
    assert [m for m in with_tempo if "[" not in m.name] == without        # values, CIs, n, protocol
    names = [m.name for m in with_tempo]
    # each metric is followed by its per-tempo values, as fusion orders its per-category ones
    assert names[:3] == ["oks_ap", "oks_ap[fast]", "oks_ap[slow]"]
    assert names[names.index("kp_f"):] == ["kp_f", "kp_f[fast]", "kp_f[slow]"]
    assert task.score(eps, preds, 1) == with_tempo                         # seeded
    extras = task.extras(eps, preds)
    json.dumps(extras, allow_nan=False)
    assert extras["clean_by_tempo"]["slow"]["oks"]["AP"] == pytest.approx(_by_name(with_tempo)["oks_ap[slow]"].value)
    assert "clean_by_tempo" not in task.extras(eps[:2], preds[:2])


def test_no_suffixed_metrics_with_one_tempo(dance):
    _, eps, preds = dance
    task = _task()
    slow = [i for i, e in enumerate(eps) if e.labels["tempo"] == "slow"]
    one = task.score([eps[i] for i in slow], [preds[i] for i in slow], 0)
    assert one and not [m.name for m in one if "[" in m.name]
    coco = datasets.get("coco")().episodes()                             # no tempo label at all
    assert not [m.name for m in task.score(coco, [], 0) if "[" in m.name]
    # a tempo on only some episodes is one value: no groups either
    mixed = [replace(coco[0], labels={**coco[0].labels, "tempo": "fast"}), *coco[1:]]
    assert not [m.name for m in task.score(mixed, [], 0) if "[" in m.name]


def test_perturbed_copies_and_drops_keep_to_all_episodes(dance):
    """Robustness copies carry the tempo label too; only clean episodes form the groups, and the drops stay
    over every episode."""
    _, eps, _ = dance
    eps = eps[1:3]                                                        # one slow, one fast, 3 frames each
    short = [replace(e, joints2d=e.joints2d[:3], boxes=e.boxes[:3], track_ids=None,
                     meta={**e.meta, "area": e.meta["area"][:3], "image_ids": e.meta["image_ids"][:3],
                           "frame_moves": e.meta["frame_moves"][:3]}) for e in eps]
    task = _task(perturbations=("blur",))
    prepared = task.prepare(short, 0)
    preds = _noisy_predictions(prepared, seed=1)
    m = _by_name(task.score(prepared, preds, 0))
    assert m["oks_ap_blur_drop"].n == 2 and "oks_ap_blur_drop[slow]" not in m
    assert m["oks_ap[slow]"].n == 1 and m["oks_ap[fast]"].n == 1


def test_protocol_hash_is_version_2_and_inputs_unchanged():
    task = Keypoints2DTask()
    assert task.inputs_hash() == "f65c049fa083"        # the prepared episodes are the same: stored runs rescore
    assert task.protocol_hash() != "cfaae6adb53b"      # v1, before per-tempo metrics
