"""Frames per second of dense-trajectory feature extraction on 320x240 video, beside paper 002's ~20 fps.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python -m pytest benchmarks/test_dense_traj_speed.py --benchmark-only -s``

Paper 002 section 4.2: the on-line system "operates approximately at 20 fps on an Intel i7 CPU", with frames
downsampled by 2 in space and time. ``online`` is that setting (the default config: 160x120, every 2nd
frame, one scale); ``native-1scale`` and ``full`` (Wang et al.'s 8 scales, capped at 6 by the 240 px height)
process every 320x240 frame. Input fps counts frames of the 320x240 stream (a skipped frame costs nothing).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("cv2")

from bench.methods.dense_traj import DenseTrajConfig  # noqa: E402
from bench.methods.dense_traj.tracking import DenseTracker, grey_frames  # noqa: E402

PAPER_FPS = 20.0
CONFIGS = {
    "online": DenseTrajConfig(),
    "native-1scale": DenseTrajConfig(input_scale=1.0, frame_step=1, scales=1),
    "full": DenseTrajConfig.full(),
}


@pytest.fixture(scope="module")
def video() -> list[np.ndarray]:
    """90 frames (3 s) of a rendered simulated gesture at 320x240, BGR."""
    from bench.sim.simulate import render_episode, simulate_episodes

    ep = simulate_episodes("gestures", subjects=1, reps=1, seed=0, classes=("Help",), kinect=False)[0]
    frames, _, _ = render_episode(ep, seed=0)
    return [np.ascontiguousarray(f[..., ::-1]) for f in frames[:90]]


def test_online_mode_fps(benchmark, perf, video):
    """The on-line system (activity detector + classifier, small config) streaming 320x240 frames."""
    from dataclasses import replace

    from bench.methods.dense_traj import DTBoVW
    from bench.methods.dense_traj.online import measure_online_fps
    from bench.sim.simulate import rendered_episode, simulate_episodes

    train = []
    for ep in simulate_episodes("gestures", subjects=1, reps=2, seed=1, classes=("Help", "WantStandUp"),
                                kinect=False):
        r = rendered_episode(ep, seed=1)
        train.append(replace(r, labels={**r.labels, "action": r.labels["gesture"]}))
    model = DTBoVW()
    model.use_cache = False
    model.fit(train, "action")
    res = benchmark.pedantic(lambda: measure_online_fps(model, video), rounds=1, warmup_rounds=0, iterations=1)
    benchmark.extra_info.update({"input_fps": res["fps"], "paper_fps": PAPER_FPS})
    print(f"\ndense-traj on-line mode : {res['fps']:6.1f} input fps at 320x240, detections {res['detections']} "
          f"| paper 002: ~{PAPER_FPS:.0f} fps (Intel i7)")
    assert res["fps"] > 0
    perf.figure("video.dense_traj_online_system", res["fps"], unit="fps", floor=None, section="video",
                what="dense trajectories, the on-line system (activity detector + classifier, small config), "
                     "320x240 input",
                reference=f"paper 002: ~{PAPER_FPS:.0f} fps on an Intel i7, frames halved in space and time")


@pytest.mark.parametrize("name", list(CONFIGS))
def test_dense_traj_fps(benchmark, perf, name, video):
    cfg = CONFIGS[name]
    assert video[0].shape[:2] == (240, 320)

    def run():
        grey = grey_frames(video, input_scale=cfg.input_scale, frame_step=cfg.frame_step)
        tracker = DenseTracker(cfg.track_params(), grey.shape[2], grey.shape[1], to_original=320 / grey.shape[2],
                               frame_step=cfg.frame_step)
        return sum(len(tracker.push(g)) for g in grey)

    rounds = 1 if name == "full" else 2
    t0 = time.perf_counter()
    n_traj = benchmark.pedantic(run, rounds=rounds, warmup_rounds=0, iterations=1)
    seconds = (time.perf_counter() - t0) / rounds
    fps = len(video) / seconds
    benchmark.extra_info.update({"input_fps": fps, "paper_fps": PAPER_FPS, "trajectories": n_traj,
                                 "what": f"dense-traj {name}: feature extraction, 320x240 input"})
    print(f"\ndense-traj {name:14s}: {fps:6.1f} input fps at 320x240 ({n_traj} trajectories) "
          f"| paper 002: ~{PAPER_FPS:.0f} fps on-line (Intel i7)")
    settings = {"online": "the paper's on-line setting (160x120, every 2nd frame, one scale), extraction only",
                "native-1scale": "every 320x240 frame, one scale", "full": "every 320x240 frame, `full()` scales"}
    perf.figure(f"video.dense_traj_{name}", fps, unit="fps", floor=None, section="video",
                what=f"dense-trajectory extraction, {settings[name]}, 320x240 input ({n_traj} trajectories)",
                reference=f"paper 002: ~{PAPER_FPS:.0f} fps on-line (Intel i7)")
