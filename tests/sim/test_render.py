import numpy as np
import pytest

pytest.importorskip("cv2")

from bench.sim.body import SIM_JOINTS
from bench.sim.render import Camera, project, render_people, write_video
from bench.sensors.streams import episode_rng
from bench.sim.simulate import (
    episode_camera,
    render_episode,
    simulate_episodes,
)

_I = {n: i for i, n in enumerate(SIM_JOINTS)}


@pytest.fixture(scope="module")
def spin():
    return simulate_episodes("dance", subjects=1, reps=1, seed=0, tempo="fast", classes=("spin",))[0]


def test_2d_ground_truth_is_the_direct_projection(spin):
    frames, j2d, boxes = render_episode(spin, seed=0, distractors=1)
    T, J = spin.joints3d.shape[:2]
    assert frames.shape == (T, 240, 320, 3) and frames.dtype == np.uint8
    assert j2d.shape == (T, 2, J, 3) and boxes.shape == (T, 2, 4)
    cam = episode_camera(spin)
    # pinhole by hand: K [R | t] X
    pc = spin.joints3d @ cam.R.T + cam.t
    uv = (pc @ cam.K.T)[..., :2] / pc[..., 2:]
    assert np.allclose(j2d[:, 0, :, :2], uv, atol=1e-9)
    assert np.allclose(j2d[:, 0, :, :2], project(cam, spin.joints3d)[..., :2])
    assert set(np.unique(j2d[..., 2])) <= {0.0, 1.0, 2.0}
    # boxes hold the visible joints of the subject
    x, y, w, h = (boxes[:, 0, k, None] for k in range(4))
    seen = j2d[:, 0, :, 2] > 0
    inside = (j2d[:, 0, :, 0] >= x - 1) & (j2d[:, 0, :, 0] <= x + w + 1) & (j2d[:, 0, :, 1] >= y - 1) & \
        (j2d[:, 0, :, 1] <= y + h + 1)
    assert inside[seen].all()


def test_joints_outside_the_image_have_visibility_zero(spin):
    close = Camera.look_at((0.0, 1.6, 1.2), (0.0, 1.5, 0.0), size=(160, 120))
    _, j2d, _ = render_episode(spin, close, occlusion=0, distractors=0, seed=0)
    u, v, vis = j2d[:, 0, :, 0], j2d[:, 0, :, 1], j2d[:, 0, :, 2]
    out = (u < -0.5) | (u > 159.5) | (v < -0.5) | (v > 119.5)
    assert out.any() and (~out).any()
    assert (vis[out] == 0).all() and (vis[~out] > 0).all()


def test_blur_changes_pixels_not_ground_truth(spin):
    sharp, j_sharp, b_sharp = render_episode(spin, blur=False, occlusion=0, distractors=0, seed=0)
    blurred, j_blur, b_blur = render_episode(spin, blur=True, occlusion=0, distractors=0, seed=0)
    np.testing.assert_array_equal(j_sharp, j_blur)
    np.testing.assert_array_equal(b_sharp, b_blur)
    diff = np.abs(sharp.astype(int) - blurred.astype(int)).reshape(len(sharp), -1).mean(-1)
    speed = np.linalg.norm(np.diff(j_sharp[:, 0, :, :2], axis=0), axis=-1).max(-1)
    assert diff[1:][speed > 8].min() > 0            # frames with fast image motion are blurred
    assert diff[0] == 0                             # the first frame has no previous instant to blur over


def test_occluders_change_pixels_and_mark_joints_occluded(spin):
    people = [spin.meta["sim_joints3d"]]
    cam = episode_camera(spin)
    clear = render_people(people, [1.7], cam, fps=spin.fps, rng=episode_rng(0, "x", "r"), occlusion=0, blur=False)
    occl = render_people(people, [1.7], cam, fps=spin.fps, rng=episode_rng(0, "x", "r"), occlusion=3, blur=False)
    assert occl.occluder_mask.any() and not clear.occluder_mask.any()
    assert (occl.frames != clear.frames).any()
    uv = np.round(occl.joints2d[..., :2]).astype(int)
    vis = occl.joints2d[..., 2]
    ok = vis > 0
    under = np.zeros_like(ok)
    under[ok] = occl.occluder_mask[uv[..., 1][ok], uv[..., 0][ok]]
    assert under.any() and (vis[under] == 1).all()
    assert (vis[ok & ~under] >= 1).all()
    # the occluders alone add occluded flags on top of what the body hides itself
    assert (occl.joints2d[..., 2] == 1).sum() > (clear.joints2d[..., 2] == 1).sum()


def test_self_occlusion_hides_the_face_of_a_subject_facing_away():
    ep = simulate_episodes("cad60", subjects=1, reps=1, seed=0, classes=("writing on whiteboard",), kinect=False)[0]
    cam = episode_camera(ep)
    res = render_people([ep.meta["sim_joints3d"]], [1.7], cam, fps=ep.fps, rng=episode_rng(0, "w", "r"),
                        occlusion=0, blur=False)
    nose = res.joints2d[:, 0, _I["nose"], 2]
    assert (nose == 1).mean() > 0.8


def test_distractors_are_drawn_with_their_own_ground_truth(spin):
    _frames, j2d, boxes = render_episode(spin, occlusion=0, distractors=2, seed=4)
    assert j2d.shape[1] == 3
    assert np.isfinite(boxes[:, 1:, 0]).any()


def test_write_video_round_trips_frame_count(tmp_path, spin):
    import cv2

    frames, _, _ = render_episode(spin, seed=0)
    path = write_video(frames[:20], tmp_path / "clip.mp4", fps=30)
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 20
