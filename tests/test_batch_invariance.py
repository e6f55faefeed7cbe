"""An episode's prediction does not depend on the other episodes in the call: ``predict([e])`` against
``predict([e, others...])`` for every registered method, each fitted once on a small simulated set.

Exact where the method promises it (``Method.batch_tolerance == 0``: the same bits on the same machine and
thread count); within the method's stated relative tolerance where batched kernels round differently.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bench.methods.registry import methods as baselines

pytest.importorskip("torch")
pytest.importorskip("cv2")


def _split(eps, test_subject="s02"):
    return [e for e in eps if e.subject != test_subject], [e for e in eps if e.subject == test_subject]


@pytest.fixture(scope="module")
def fusion():
    from bench.sim.simulate import simulate_episodes
    from bench.tasks.fusion import FusionTask

    train, test = _split(simulate_episodes("dlsam", subjects=2, reps=1, seed=0, classes=("walking", "box step")))
    task = FusionTask()
    return task.prepare(train, 0), task.prepare(test, 0)[:3]


@pytest.fixture(scope="module")
def action():
    from bench.sim.simulate import simulate_episodes

    return _split(simulate_episodes("kard", subjects=2, reps=1, seed=0, classes=("High arm wave", "Bend", "Walk")))


@pytest.fixture(scope="module")
def video_action(tmp_path_factory):
    from bench.sim.registered import GesturesSim
    from bench.sim.synth import synth

    root = synth("gestures", tmp_path_factory.mktemp("g") / "gestures", subjects=2, reps=1, seed=0,
                 classes=("Help", "WantStandUp"))
    return _split(GesturesSim(root).episodes())      # the simulated set's adapter carries its camera


@pytest.fixture(scope="module")
def angles():
    from bench.sim.simulate import simulate_episodes
    from bench.tasks.joint_angles import JointAnglesTask

    train, test = _split(simulate_episodes("gestures", subjects=2, reps=1, seed=0, classes=("Help", "WantStandUp", "ComeHere")))
    task = JointAnglesTask()
    return task.prepare(train, 0), task.prepare(test, 0)


@pytest.fixture(scope="module")
def keypoints():
    from bench.sim.simulate import rendered_episode, simulate_episodes

    def bgr(ep):
        frames = ep.frames()
        return dataclasses.replace(ep, frames=lambda f=frames: np.ascontiguousarray(f[..., ::-1]))

    def head(ep, n=8):              # 8 frames of each test video: enough to compare, quick for BlazePose
        frames, T = ep.frames()[:n], ep.num_frames
        meta = {k: v[:n] if isinstance(v, np.ndarray) and len(v) == T else v for k, v in ep.meta.items()}
        cut = {f: getattr(ep, f)[:n] for f in ("joints3d", "joints2d", "confidence", "angles", "boxes", "track_ids")
               if getattr(ep, f) is not None}
        return dataclasses.replace(ep, **cut, frames=lambda f=frames: f, meta=meta)

    eps = simulate_episodes("dance", subjects=2, reps=1, seed=0, tempo="fast", classes=("jump", "spin"))
    train, test = _split([bgr(rendered_episode(e, seed=0)) for e in eps])
    return train, [head(e) for e in test]


def _config(name: str):
    """The small configs the methods' own tests train (None: the method's default)."""
    from tests.methods.test_detr_cmac import TINY as DETR
    from tests.methods.test_dlsam import TOY, TOY_ASSIM
    from tests.methods.test_hrnet import TINY as HRNET
    from tests.methods.test_joint_angles import SMALL as SPARSE
    from tests.methods.test_skeleton_cnn import TOY as CNN

    cls = baselines.get(name)
    table = {
        "dlsam": lambda: cls.Config(**TOY, **TOY_ASSIM), "dlsam-m4": lambda: cls.Config(**TOY, **TOY_ASSIM),
        "dlsam-m4-keep": lambda: cls.Config(**TOY, **TOY_ASSIM), "dlspf": lambda: cls.Config(**TOY, particles=4),
        "hrnet-w32": lambda: cls.Config(**HRNET), "mc-hrnet-am": lambda: cls.Config(**HRNET),
        "angles-sparse": lambda: SPARSE, "skeleton-cnn": lambda: CNN, "detr-cmac": lambda: DETR,
    }
    return table[name]() if name in table else None


# Which data each method is fitted and tested on; a new method without an entry fails the coverage test.
DATA = {
    **{m: "fusion" for m in ("hold-last", "ekf", "ekf-ca", "dlsam", "dlsam-m4", "dlsam-m4-keep", "dlspf")},
    **{m: "action" for m in ("knn-dtw", "majority", "skeleton-cnn")},
    **{m: "video_action" for m in ("dt-bovw", "dt-vlad", "dt-fisher", "dt-bovw-bbox", "dt-vlad-bbox",
                                   "dt-fisher-bbox")},
    **{m: "angles" for m in ("angles-raw", "angles-sparse", "angles-ekf")},
    **{m: "keypoints" for m in ("mean-pose", "hrnet-w32", "mc-hrnet-am", "blazepose", "pose-tracker",
                                "detr-cmac")},
}
TASK = {"fusion": "fusion", "action": "action", "video_action": "action", "angles": "joint-angles",
        "keypoints": "keypoints2d"}


def test_every_registered_method_is_covered():
    assert set(DATA) == set(baselines), "add the new method to DATA (and _config if it needs a small config)"


def _same(a, b, tolerance: float, where: str) -> None:
    assert a.episode_id == b.episode_id and a.label == b.label, where
    arrays_a, arrays_b = a.arrays(), b.arrays()
    assert arrays_a.keys() == arrays_b.keys(), where
    for field, x in arrays_a.items():
        y = arrays_b[field]
        if tolerance == 0 or x.dtype.kind not in "fc":
            np.testing.assert_array_equal(x, y, err_msg=f"{where}: {field}")
        else:
            np.testing.assert_allclose(x, y, rtol=tolerance, atol=tolerance, err_msg=f"{where}: {field}")


@pytest.mark.parametrize("name", sorted(DATA))
def test_prediction_of_an_episode_does_not_depend_on_the_others(name, request, bench_cache):
    train, test = request.getfixturevalue(DATA[name])
    cls = baselines.get(name)
    task = "tracking" if name in ("pose-tracker", "detr-cmac") else TASK[DATA[name]]
    if name == "blazepose":
        from bench.methods.blazepose import BlazePoseConfig

        try:
            BlazePoseConfig().resolved_model_path()
        except Exception as exc:          # the bundled model file is optional in a source checkout
            pytest.skip(f"no BlazePose model: {exc}")
    method = cls(_config(name), seed=0)
    method.fit(train, task)
    assert len(test) >= 2, "needs other episodes to share the call"
    alone = [method.predict([ep])[0] for ep in test]
    together = method.predict(list(test))
    reversed_ = method.predict(list(reversed(test)))[::-1]
    for ep, a, b, c in zip(test, alone, together, reversed_):
        _same(a, b, cls.batch_tolerance, f"{name} {ep.id}: alone vs with the others")
        _same(a, c, cls.batch_tolerance, f"{name} {ep.id}: alone vs in reversed order")
