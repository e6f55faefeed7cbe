import numpy as np
import pytest

from bench.sim.motions import CLASSES
from bench.sim.simulate import DATASETS, simulate_episodes
from bench.core.errors import ConfigError
from bench.geometry.skeletons import LAYOUTS, root_relative


@pytest.mark.parametrize("dataset", list(DATASETS))
def test_every_dataset_yields_labelled_episodes_in_its_layout(dataset):
    cfg = DATASETS[dataset]
    eps = simulate_episodes(dataset, subjects=2, reps=1, seed=1)
    assert len(eps) == len(CLASSES[dataset]) * 2 * len(cfg.tempos)
    assert len({e.id for e in eps}) == len(eps)
    for e in eps:
        assert e.synthetic and e.dataset == dataset and e.subject in ("s01", "s02")
        assert e.labels[cfg.label] in CLASSES[dataset] and e.labels["tempo"] in cfg.tempos
        assert e.labels["repetition"] == "1"
        assert e.skeleton is LAYOUTS[cfg.layout]
        assert e.joints3d.shape[1:] == (LAYOUTS[cfg.layout].num_joints, 3)
        assert e.angles.shape == (e.num_frames, 4) and np.isfinite(e.angles).all()
        if cfg.kinect:
            assert set(np.unique(e.confidence)) <= {0.0, 0.5, 1.0}
            assert (np.isnan(e.joints3d).any(-1) == (e.confidence == 0)).all()
        else:
            assert e.confidence is None and np.isfinite(e.joints3d).all()
    if dataset == "dlsam":
        assert {e.labels["category"] for e in eps} == {"daily", "dance", "sport"}


def test_same_arguments_give_identical_arrays():
    a = simulate_episodes("kard", subjects=2, reps=2, seed=7, classes=("Drink", "Phone Call"))
    b = simulate_episodes("kard", subjects=2, reps=2, seed=7, classes=("Drink", "Phone Call"))
    c = simulate_episodes("kard", subjects=2, reps=2, seed=8, classes=("Drink", "Phone Call"))
    for x, y in zip(a, b):
        assert x.id == y.id and x.labels == y.labels
        np.testing.assert_array_equal(x.joints3d, y.joints3d)
        np.testing.assert_array_equal(x.confidence, y.confidence)
        np.testing.assert_array_equal(x.angles, y.angles)
    assert not all(x.joints3d.shape == z.joints3d.shape and np.allclose(x.joints3d, z.joints3d, equal_nan=True)
                   for x, z in zip(a, c))
    pytest.importorskip("cv2")
    from bench.sim.simulate import render_episode

    f1, j1, b1 = render_episode(a[0], seed=3)
    f2, j2, b2 = render_episode(b[0], seed=3)
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_array_equal(j1, j2)
    np.testing.assert_array_equal(b1, b2)


def test_layout_override_and_kinect_noise_level():
    (sim,) = simulate_episodes("kard", subjects=1, reps=1, seed=0, layout="sim", classes=("Walk",))
    assert sim.joints3d.shape[1] == 30 and sim.angles is None
    (coco,) = simulate_episodes("kard", subjects=1, reps=1, seed=0, layout="coco17", classes=("Walk",))
    assert coco.joints3d.shape[1] == 17
    (ep,) = simulate_episodes("kard", subjects=1, reps=1, seed=0, classes=("Bend",))
    err = np.linalg.norm(ep.joints3d - ep.joints3d_true, axis=-1)
    tracked = ep.confidence == 1
    assert 0.005 < np.nanmedian(err[tracked]) < 0.05       # cm-level jitter at ~2.7 m
    (clean,) = simulate_episodes("kard", subjects=1, reps=1, seed=0, classes=("Bend",), kinect=False)
    np.testing.assert_array_equal(clean.joints3d, ep.joints3d_true)


def test_sit_down_angles_go_from_straight_to_right_angles():
    (ep,) = simulate_episodes("kard", subjects=1, reps=1, seed=0, classes=("Sit down",))
    knees = ep.angles[:, 2:]
    assert (knees[:3] > 160).all() and (np.abs(knees[-3:] - 90) < 20).all()


def _features(ep, n=32):
    """Time-normalised, root-relative raw joints; Kinect dropouts filled by interpolation over time."""
    x = ep.joints3d.copy()
    T = len(x)
    t = np.arange(T)
    for j in range(x.shape[1]):
        for c in range(3):
            ok = np.isfinite(x[:, j, c])
            x[:, j, c] = np.interp(t, t[ok], x[ok, j, c]) if ok.any() else 0.0
    x = root_relative(x, ep.skeleton).reshape(T, -1)
    g = np.linspace(0, T - 1, n)
    return np.stack([np.interp(g, t, x[:, k]) for k in range(x.shape[1])], -1).ravel()


def test_kard_classes_are_learnable_but_not_trivial():
    eps = simulate_episodes("kard", subjects=8, reps=2, seed=0)
    X = np.stack([_features(e) for e in eps])
    y = np.array([e.labels["action"] for e in eps])
    train = np.array([e.subject in ("s01", "s02", "s03", "s04", "s05") for e in eps])
    classes = sorted(set(y))
    centroids = np.stack([X[train & (y == c)].mean(0) for c in classes])
    pred = np.array(classes)[np.argmin(((X[~train, None] - centroids[None]) ** 2).sum(-1), axis=1)]
    acc = float((pred == y[~train]).mean())
    print(f"nearest-centroid accuracy on held-out subjects: {acc:.3f} (chance {1 / len(classes):.3f})")
    assert 3 / len(classes) < acc < 0.95


def test_bad_arguments_are_config_errors():
    with pytest.raises(ConfigError, match="unknown simulated dataset 'kad'"):
        simulate_episodes("kad", subjects=1, reps=1, seed=0)
    with pytest.raises(ConfigError, match="unknown layout"):
        simulate_episodes("kard", subjects=1, reps=1, seed=0, layout="h36m")
    with pytest.raises(ConfigError, match="tempo must be"):
        simulate_episodes("dance", subjects=1, reps=1, seed=0, tempo="allegro")
    with pytest.raises(ConfigError, match="unknown kard classes"):
        simulate_episodes("kard", subjects=1, reps=1, seed=0, classes=("Moonwalk",))
    with pytest.raises(ConfigError, match="subjects >= 1"):
        simulate_episodes("kard", subjects=0, reps=1, seed=0)


def test_kinect_model_swaps_drops_and_is_seeded():
    from bench.sensors.kinect import KinectModel
    from bench.geometry.skeletons import KARD15

    (ep,) = simulate_episodes("kard", subjects=1, reps=1, seed=0, classes=("Walk",), kinect=False)
    gt, sensor = ep.joints3d, np.array([0.0, 1.0, 2.7])
    quiet = KinectModel(base_std=0.0, depth_coeff=0.0, p_drop=0.0, p_infer=0.0, p_swap=0.0)
    out, conf = quiet.observe(gt, KARD15, sensor=sensor, seed=0, episode_id="e")
    np.testing.assert_allclose(out, gt)
    assert (conf == 1).all()
    swappy = KinectModel(base_std=0.0, depth_coeff=0.0, p_drop=0.0, p_infer=0.0, p_swap=1.0, swap_len=1e9)
    out, _ = swappy.observe(gt, KARD15, sensor=sensor, seed=0, episode_id="e")
    lh, rh = KARD15.index("LeftHand"), KARD15.index("RightHand")
    np.testing.assert_allclose(out[:, lh], gt[:, rh])
    a = KinectModel().observe(gt, KARD15, sensor=sensor, seed=5, episode_id="e")
    b = KinectModel().observe(gt, KARD15, sensor=sensor, seed=5, episode_id="e")
    np.testing.assert_array_equal(a[0], b[0])
    far = KinectModel().observe(gt + np.array([0.0, 0.0, -3.0]), KARD15, sensor=sensor, seed=5, episode_id="e")
    near_err = np.nanmedian(np.linalg.norm(a[0] - gt, axis=-1))
    far_err = np.nanmedian(np.linalg.norm(far[0] - (gt + [0.0, 0.0, -3.0]), axis=-1))
    assert far_err > 1.5 * near_err                       # jitter grows with range
