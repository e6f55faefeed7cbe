import numpy as np
import pytest

from bench.sim.body import (
    EULER,
    PARENTS,
    SIM,
    SIM_JOINTS,
    forward_kinematics,
    make_body,
    rotation,
)
from bench.geometry.skeletons import LAYOUTS

J = len(SIM_JOINTS)


def _rest(body, T=1):
    root = np.tile([0.0, body.hip_height, 0.0], (T, 1))
    return forward_kinematics(body, np.zeros((T, J, 3)), root, np.zeros((T, 3)))


def test_bone_lengths_scale_with_stature():
    small, tall = make_body(1.5).bone_lengths(), make_body(1.9).bone_lengths()
    for name in small:
        assert tall[name] == pytest.approx(small[name] * 1.9 / 1.5, rel=1e-12)
    # Winter / Drillis-Contini fractions of stature
    b = make_body(1.75).bone_lengths()
    assert b["left_elbow"] == pytest.approx(0.186 * 1.75)     # upper arm
    assert b["right_wrist"] == pytest.approx(0.146 * 1.75)    # forearm
    assert b["left_knee"] == pytest.approx(0.245 * 1.75)      # thigh
    assert b["right_ankle"] == pytest.approx(0.246 * 1.75)    # shank


def test_rest_pose_fk_matches_bone_lengths_and_stature():
    for stature, leg in ((1.55, 0.95), (1.8, 1.06)):
        body = make_body(stature, leg_ratio=leg)
        pos = _rest(body)[0]
        for j in range(1, J):
            assert np.linalg.norm(pos[j] - pos[PARENTS[j]]) == pytest.approx(np.linalg.norm(body.offsets[j]))
        assert pos[SIM_JOINTS.index("head_top"), 1] == pytest.approx(stature)   # trunk absorbs the leg ratio
        assert pos[SIM_JOINTS.index("left_ankle"), 1] == pytest.approx(0.039 * leg * stature)
        feet = pos[[SIM_JOINTS.index(n) for n in ("left_heel", "left_toe", "right_heel", "right_toe")], 1]
        assert np.all(feet > 0) and np.all(feet < 0.03)


def test_fk_is_vectorised_and_rotations_are_rotations():
    rng = np.random.default_rng(0)
    ang = rng.uniform(-1, 1, (5, J, 3))
    for order in set(EULER):
        R = rotation(ang, order)
        assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-12)
        assert np.allclose(np.linalg.det(R), 1.0)
    body = make_body(1.7)
    root, rot = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    batch = forward_kinematics(body, ang, root, rot)
    one = np.stack([forward_kinematics(body, ang[t:t + 1], root[t:t + 1], rot[t:t + 1])[0] for t in range(5)])
    assert np.allclose(batch, one)
    for j in range(1, J):   # rotations keep bone lengths
        assert np.allclose(np.linalg.norm(batch[:, j] - batch[:, PARENTS[j]], axis=-1), np.linalg.norm(body.offsets[j]))


def test_arm_elevation_convention():
    body = make_body(1.75)
    ang = np.zeros((1, J, 3))
    ls = SIM_JOINTS.index("left_shoulder")
    ang[0, ls] = (0.0, -np.pi / 2, 0.0)     # elevation 90 in the forward plane
    pos = forward_kinematics(body, ang, np.array([[0, 1, 0]]), np.zeros((1, 3)))[0]
    d = pos[SIM_JOINTS.index("left_elbow")] - pos[ls]
    assert d[2] > 0.3 and abs(d[1]) < 1e-9   # straight forward (+z)


def test_maps_cover_every_layout():
    for name in ("coco17", "mpii16", "cad60", "kard15", "unity18"):
        m = SIM.maps[name]
        assert len(m) == LAYOUTS[name].num_joints and min(m) >= 0, name
    coco = SIM.maps["coco17"]
    assert [SIM_JOINTS[i] for i in coco[:5]] == ["nose", "left_eye", "right_eye", "left_ear", "right_ear"]
    mpii = dict(zip(LAYOUTS["mpii16"].joints, (SIM_JOINTS[i] for i in SIM.maps["mpii16"])))
    assert mpii["head_top"] == "head_top" and mpii["upper_neck"] == "upper_neck" and mpii["thorax"] == "thorax"
    blaze = SIM.maps["blazepose33"]
    assert 0 < sum(i < 0 for i in blaze) < 33            # fingers and mouth are not simulated
    # the layout maps agree with bench.geometry.skeletons' maps to COCO where both exist, except the Kinect hand, which
    # bench.geometry.skeletons lets stand in for the COCO wrist but the sim body has as a point of its own (the palm)
    for name in ("mpii16", "cad60", "kard15", "unity18"):
        lay = LAYOUTS[name]
        for k, j in enumerate(lay.maps["coco17"]):
            if j >= 0 and not (name in ("cad60", "kard15") and lay.joints[j].lower().endswith("hand")):
                assert SIM.maps[name][j] == SIM.maps["coco17"][k], (name, k)
