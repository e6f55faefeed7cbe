"""mean-pose: the box-only floor of the keypoints2d task. Exact on constructed data, clear errors, layouts."""

import numpy as np
import pytest

from bench.methods.mean_pose import MeanPose
from bench.core.errors import ConfigError, MethodError
from bench.geometry.skeletons import get_skeleton
from bench.core.types import Episode

COCO = get_skeleton("coco17")


def _episode(boxes, joints, skeleton=COCO, id="e"):
    return Episode(id=id, dataset="t", subject="", fps=1.0, skeleton=skeleton, joints2d=np.asarray(joints, float),
                   boxes=np.asarray(boxes, float))


def _person(box, rel, vis):
    x, y, w, h = box
    return np.concatenate([np.stack([x + rel[:, 0] * w, y + rel[:, 1] * h], -1), vis[:, None]], -1)


def test_learns_the_mean_relative_pose_and_places_it_in_each_box():
    rng = np.random.default_rng(0)
    rel_a, rel_b = rng.uniform(0, 1, (17, 2)), rng.uniform(0, 1, (17, 2))
    vis = np.full(17, 2.0)
    vis_b = vis.copy()
    vis_b[3] = 0.0                                               # joint 3 unlabelled on the second person
    boxes = [[[10, 20, 100, 200], [300, 40, 50, 80]]]
    joints = [[_person(boxes[0][0], rel_a, vis), _person(boxes[0][1], rel_b, vis_b)]]
    m = MeanPose()
    m.fit([_episode(boxes, joints)], "keypoints2d")
    want = (rel_a + rel_b) / 2
    want[3] = rel_a[3]                                           # only the labelled one counts
    np.testing.assert_allclose(m.rel, want, atol=1e-12)
    assert m.score[3] == 0.5 and m.score[0] == 1.0
    test = _episode([[[0, 0, 10, 10], [np.nan, 0, 5, 5]]], np.zeros((1, 2, 17, 3)))
    (pred,) = m.predict([test])
    np.testing.assert_allclose(pred.joints2d[0, 0, :, :2], want * 10, atol=1e-12)
    assert np.isnan(pred.joints2d[0, 1, :, :2]).all() and (pred.joints2d[0, 1, :, 2] == 0).all()
    np.testing.assert_array_equal(pred.scores, [[1.0, 0.0]])


def test_a_coco_mean_pose_fills_other_layouts_through_their_map():
    m = MeanPose()
    rel = np.linspace(0.1, 0.9, 34).reshape(17, 2)
    box = [0, 0, 100, 100]
    m.fit([_episode([[box]], [[_person(box, rel, np.full(17, 2.0))]])], "keypoints2d")
    mpii = get_skeleton("mpii16")
    (pred,) = m.predict([_episode([[box]], np.zeros((1, 1, 16, 3)), skeleton=mpii)])
    assert pred.joints2d.shape == (1, 1, 16, 3)
    k = mpii.maps["coco17"][5]                                   # COCO left_shoulder in MPII order
    np.testing.assert_allclose(pred.joints2d[0, 0, k, :2], rel[5] * 100)
    assert np.isnan(pred.joints2d[0, 0, mpii.joints.index("pelvis"), 0])


def test_errors_name_the_problem():
    m = MeanPose()
    with pytest.raises(MethodError, match="call fit"):
        m.predict([_episode([[[0, 0, 1, 1]]], np.zeros((1, 1, 17, 3)))])
    with pytest.raises(ConfigError, match="keypoints2d"):
        m.fit([], "action")
    with pytest.raises(MethodError, match="no joints2d or boxes"):
        m.fit([Episode(id="x", dataset="t", subject="", fps=1.0, skeleton=COCO)], "keypoints2d")
    with pytest.raises(MethodError, match="no training person"):
        m.fit([_episode([[[0, 0, 10, 10]]], np.zeros((1, 1, 17, 3)))], "keypoints2d")   # nothing labelled
    pt = get_skeleton("posetrack17")
    box = [0, 0, 10, 10]
    m.fit([_episode([[box]], [[_person(box, np.full((17, 2), 0.5), np.full(17, 2.0))]], skeleton=pt)], "keypoints2d")
    with pytest.raises(MethodError, match="only a COCO-17 mean pose maps"):
        m.predict([_episode([[box]], np.zeros((1, 1, 17, 3)))])
    with pytest.raises(MethodError, match="one joint layout"):
        m.fit([_episode([[box]], np.ones((1, 1, 17, 3))), _episode([[box]], np.ones((1, 1, 17, 3)), skeleton=pt)],
              "keypoints2d")
