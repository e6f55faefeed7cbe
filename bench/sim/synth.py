"""``bench data synth NAME --out DIR``: write a simulated dataset in that dataset's own on-disk format.

The real adapter is what reads it back, so every benchmark runs offline on data in the published layout:

| name     | format written                                   | what the files hold                                  |
|----------|--------------------------------------------------|------------------------------------------------------|
| kard     | KARD ``aAA_sSS_eNN_realworld.txt`` / ``_screen``  | Kinect-model joints in the sensor frame, mm          |
| cad60    | CAD-60 ``dataN/<id>.txt`` + ``activityLabel.txt`` | Kinect-model joints in the sensor frame, mm          |
| service  | the same CAD-60 files, paper 003's 7 activities   | Kinect-model joints in the sensor frame, mm          |
| gestures | labels.csv + mocap/*.npz + videos/*.mp4          | clean mocap joints and angles, rendered RGB video    |
| dance    | COCO-keypoint JSON + videos/*.mp4                | exact 2D keypoints of the rendered dancers           |
| dlsam    | ``motion_<category>(<k>).pkl``                    | truth, headset upper body, delayed phone full body   |
| aistpp   | ``keypoints3d/<seq>.pkl`` in cm                   | clean dance motion (COCO-17, 60 fps)                 |

Kinect formats carry sensor noise, as the real files do; the clean truth the simulator knows (joints in the
same frame and the hip/knee angles) goes to a sidecar ``truth/<episode id>.npz`` that adapters attach to
``Episode.joints3d_true`` and ``Episode.angles`` (real datasets have no such folder).

Canonical output: the files are the same bytes on every machine, so a simulated set has one revision
everywhere (``datasets/synthetic/revisions.json`` holds each registered set's; ``bench data verify`` checks).
The simulator's floating point is not the same everywhere: the BLAS kernel chosen for the CPU (OpenBLAS picks
one per core type), numpy's SIMD loops and torch's dispatch level change the last bits of projections, frame
changes and angles (measured: up to 2e-15 m, 1e-13 degrees, 1e-13 px). So every number is rounded to a fixed
decimal grid just before it is written (:func:`canonical`): 10 µm for positions, 1e-4 degrees, 1e-3 px,
1e-4 for confidences; far below any sensor's noise, and coarse enough that a last-bit difference moves a value
across a rounding midpoint for about one value in 10^10. Containers are written without compression (an npz
deflated by another zlib build would differ) and with fixed metadata.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from bench.core.cache import cache_root
from bench.core.errors import ConfigError, did_you_mean
from bench.core.hashing import stable_hash
from bench.core.types import Episode
from bench.geometry.camera import Camera

__all__ = ["SYNTH", "synth", "cached_synth", "canonical", "world_to_sensor", "SIM_DATASETS"]

SYNTH_VERSION = 2   # bump when what every synthetic dataset holds changes: it is part of the cache key
# 2: canonical output (every number rounded to a fixed grid before it is written, uncompressed truth sidecars)
# per simulator, where only its output changed (bumping SYNTH_VERSION would re-key every simulated set)
SYNTH_VERSIONS: dict[str, int] = {}

# The decimal grids of :func:`canonical` (see the module docstring).
POSITION_DECIMALS = 5      # metres: 10 µm
ANGLE_DECIMALS = 4         # degrees
PIXEL_DECIMALS = 3         # image coordinates and box sides, px
CONFIDENCE_DECIMALS = 4


def synth_version(name: str) -> int | str:
    """The version of simulator ``name``'s output ("1.1": SYNTH_VERSION 1, its own fix 1): part of its cache key
    and of its SYNTHETIC.json."""
    return f"{SYNTH_VERSION}.{SYNTH_VERSIONS[name]}" if name in SYNTH_VERSIONS else SYNTH_VERSION


def world_to_sensor(points: np.ndarray, camera: Camera) -> np.ndarray:
    """World points (metres, Y up) into the OpenNI sensor frame (metres, X right, Y up, Z away from the sensor)."""
    R = np.asarray(camera.R, dtype=float)
    t = np.asarray(camera.t, dtype=float)
    cam = points @ R.T + t              # OpenCV camera frame: y down
    return cam * np.array([1.0, -1.0, 1.0])


def _hold_dropouts(x: np.ndarray) -> np.ndarray:
    """Kinect files hold a value for every joint: a dropped joint keeps its last position (NITE's behaviour);
    a joint dropped from the first frame takes its first seen one. The confidence still says it was lost."""
    x = x.copy()
    t, j = x.shape[:2]
    for k in range(j):
        ok = np.isfinite(x[:, k]).all(axis=1)
        if not ok.any():
            x[:, k] = 0.0
            continue
        idx = np.where(ok, np.arange(t), -1)
        idx = np.maximum.accumulate(idx)
        idx[idx < 0] = np.argmax(ok)
        x[:, k] = x[idx, k]
    return x


def _in_sensor_frame(ep: Episode) -> Episode:
    cam = ep.camera
    truth = None if ep.joints3d_true is None else world_to_sensor(np.asarray(ep.joints3d_true), cam)
    return replace(ep, joints3d=_hold_dropouts(world_to_sensor(ep.joints3d, cam)), joints3d_true=truth)


def _round(x, decimals: int):
    if x is None:
        return None
    x = np.asarray(x, dtype=np.float64)
    # np.round multiplies, rounds half to even and divides: IEEE basic operations, the same on every CPU
    return np.round(x, decimals) + 0.0     # + 0.0: -0.0 becomes 0.0, so the bytes do not depend on a sign of zero


def canonical(ep: Episode) -> Episode:
    """``ep`` with every number a writer reads rounded to the grids above: joints, confidences, angles, 2D
    keypoints and boxes, sensor streams, the clean truth and KARD's screen depth."""
    meta = dict(ep.meta)
    if meta.get("screen_depth") is not None:
        meta["screen_depth"] = _round(meta["screen_depth"], POSITION_DECIMALS)
    joints2d = None
    if ep.joints2d is not None:
        joints2d = np.array(ep.joints2d, dtype=np.float64)
        joints2d[..., :2] = _round(joints2d[..., :2], PIXEL_DECIMALS)
    streams = tuple(replace(s, joints=_round(s.joints, POSITION_DECIMALS)) for s in ep.streams)
    return replace(ep, joints3d=_round(ep.joints3d, POSITION_DECIMALS),
                   confidence=_round(ep.confidence, CONFIDENCE_DECIMALS), angles=_round(ep.angles, ANGLE_DECIMALS),
                   joints2d=joints2d, boxes=_round(ep.boxes, PIXEL_DECIMALS), streams=streams, meta=meta,
                   joints3d_true=_round(ep.joints3d_true, POSITION_DECIMALS))


def _write_truth(root: Path, episodes: Sequence[Episode]) -> None:
    """The clean truth beside Kinect-format files; ``episodes`` are canonical. Uncompressed: deflate output
    depends on the zlib build, and these bytes are part of the revision."""
    (root / "truth").mkdir(parents=True, exist_ok=True)
    for ep in episodes:
        true = np.asarray(ep.joints3d if ep.joints3d_true is None else ep.joints3d_true, dtype=np.float64)
        np.savez(root / "truth" / f"{ep.id}.npz", joints3d=true, angles=np.asarray(ep.angles, dtype=np.float64))


def _screen(ep: Episode) -> Episode:
    """KARD's ``_screen.txt``: the sensor-frame joints projected to the 640x480 depth image (u, v, depth)."""
    K = np.asarray(ep.camera.K, dtype=float) * np.array([[2.0], [2.0], [1.0]])   # the 320x240 sim camera at 640x480
    xyz = ep.joints3d * np.array([1.0, -1.0, 1.0])                            # OpenNI (y up) -> OpenCV (y down)
    uv = (xyz[..., :2] / xyz[..., 2:3]) * np.diag(K)[:2] + K[:2, 2]
    inside = (uv[..., 0] >= 0) & (uv[..., 0] < 640) & (uv[..., 1] >= 0) & (uv[..., 1] < 480) & (xyz[..., 2] > 0)
    joints2d = np.concatenate([uv, np.where(inside, 2.0, 1.0)[..., None]], axis=-1)[:, None]   # (T, 1, 15, 3)
    return replace(ep, joints2d=joints2d, meta={**ep.meta, "screen_depth": xyz[..., 2]})


def _kard(out: Path, subjects: int, reps: int, seed: int, classes=None) -> None:
    from bench.datasets import kard
    from bench.sim.simulate import simulate_episodes

    eps = [canonical(_screen(_in_sensor_frame(e)))
           for e in simulate_episodes("kard", subjects=subjects, reps=reps, seed=seed, classes=classes)]
    kard.write(eps, out)
    _write_truth(out, eps)


def _openni(module: str, out: Path, subjects: int, reps: int, seed: int, classes=None) -> None:
    """CAD-60's file layout (CAD-60 itself and the service set recorded with the same OpenNI tracker)."""
    import importlib

    from bench.sim.simulate import simulate_episodes

    writer = importlib.import_module(f"bench.datasets.{module}")
    eps = simulate_episodes(module, subjects=subjects, reps=reps, seed=seed, classes=classes)
    # 10-digit sequence ids chosen here, so the writer keeps them and the truth sidecar can use them
    eps = [_in_sensor_frame(e) for e in eps]
    eps = [canonical(replace(e, id=f"{i + 1:010d}", subject=f"Person{int(e.subject[1:])}",
                             meta={**e.meta, "sequence_id": f"{i + 1:010d}"})) for i, e in enumerate(eps)]
    writer.write(eps, out)
    _write_truth(out, eps)


def _gestures(out: Path, subjects: int, reps: int, seed: int, classes=None) -> None:
    from bench.datasets import gestures
    from bench.sim.render import write_video
    from bench.sim.simulate import render_episode, simulate_episodes

    # mocap is the clean truth; the joint-angle task simulates the RGB-D skeleton from it
    eps = [canonical(replace(e, labels={**e.labels, "action": e.labels["gesture"]}))   # the adapter's label key
           for e in simulate_episodes("gestures", subjects=subjects, reps=reps, seed=seed, kinect=False,
                                             classes=classes)]
    gestures.write(eps, out)
    (out / "videos").mkdir(exist_ok=True)
    for ep in eps:
        frames, _, _ = render_episode(ep, seed=seed)
        write_video(frames, out / "videos" / f"{ep.subject}_{ep.id}.mp4", ep.fps)


def _dance(out: Path, subjects: int, reps: int, seed: int, classes=None) -> None:
    from bench.datasets import dance
    from bench.sim.simulate import rendered_episode, simulate_episodes

    eps = []
    for ep in simulate_episodes("dance", subjects=subjects, reps=reps, seed=seed, classes=classes):
        r = rendered_episode(ep, seed=seed)
        move = ep.labels["move"].lower().replace(" ", "_").replace("-", "_")
        frames = r.frames

        def bgr(frames=frames):
            return np.ascontiguousarray(np.asarray(frames())[..., ::-1])   # the renderer gives RGB

        eps.append(canonical(replace(r, frames=bgr, meta={**r.meta, "moves": [(move, 0, r.num_frames - 1)]},
                                     labels={**r.labels, "move": move})))
    dance.write(eps, out, media="video")


def _dlsam(out: Path, subjects: int, reps: int, seed: int, classes=None) -> None:
    from bench.datasets import dlsam
    from bench.sensors.streams import SmartphoneFullBody, VRUpperBody
    from bench.sim.simulate import simulate_episodes

    eps = simulate_episodes("dlsam", subjects=subjects, reps=reps, seed=seed, fps=60.0, classes=classes)
    names = sorted({e.subject for e in eps})
    test_subjects = set(names[len(names) // 2:]) if len(names) > 1 else set()
    upper, full = VRUpperBody(joints=tuple(range(10))), SmartphoneFullBody(delay=0.0)
    out_eps = []
    for ep in eps:
        streams = (upper.stream(ep, seed), full.stream(ep, seed))   # the task applies the protocol delay
        file_index = "2" if ep.subject in test_subjects else "1"
        out_eps.append(canonical(replace(
            ep, streams=streams, labels={**ep.labels, "file_index": file_index},
            meta={**ep.meta, "sequence_key": f"{ep.labels['category']}_{ep.subject}_{ep.id}"})))
    dlsam.write(out_eps, out)


_GENRES = ("gBR", "gHO", "gJB", "gJS", "gKR", "gLH", "gLO", "gMH", "gPO", "gWA")


def _aistpp(out: Path, subjects: int, reps: int, seed: int, classes=None) -> None:
    from bench.datasets import aistpp
    from bench.sim.simulate import simulate_episodes

    eps = simulate_episodes("dance", subjects=subjects, reps=reps, seed=seed, fps=60.0, kinect=False,
                            classes=classes)
    named = []
    for i, ep in enumerate(eps):
        g = _GENRES[i % len(_GENRES)]   # synthetic: the genre code is a label slot, not a real genre
        seq = f"{g}_sBM_cAll_d{int(ep.subject[1:]):02d}_m{g[1:]}{i % 6}_ch{i % 100:02d}"
        named.append(canonical(replace(ep, id=seq)))
    seqs = [e.id for e in named]
    k = max(1, len(seqs) // 5)
    aistpp.write(named, out, splits={"train": seqs[k:], "test": seqs[:k], "ignore": []})


def _gesture_streams(out: Path, subjects: int, reps: int, seed: int, classes=None) -> None:
    """Continuous command takes in the gesture set's format: ``reps`` takes per subject, each a recording whose
    every frame is in one labelled instance (a command or a command-free stretch, NoCommand); mocap only."""
    from bench.datasets import gestures
    from bench.sim.simulate import simulate_command_takes

    if classes is not None:
        raise ConfigError("gesture-streams: every take holds all eight commands; --classes does not apply")
    eps = []
    for take in simulate_command_takes(subjects=subjects, takes=reps, seed=seed):
        for k, (label, a, b) in enumerate(take.meta["segments"]):
            rows = slice(a, b + 1)
            eps.append(canonical(replace(
                take, id=f"{take.id}_{k:02d}", labels={"action": label, "gesture": label},
                joints3d=take.joints3d[rows], angles=take.angles[rows] if take.angles is not None else None,
                meta={"video": take.id, "start_frame": a, "recording_frames": take.num_frames})))
    gestures.write(eps, out, gestures=[*gestures.GESTURES, gestures.NO_COMMAND])


SYNTH: dict[str, Callable[..., None]] = {
    "gesture-streams": _gesture_streams,
    "kard": _kard, "cad60": partial(_openni, "cad60"), "gestures": _gestures, "dance": _dance, "dlsam": _dlsam,
    "aistpp": _aistpp, "service": partial(_openni, "service"),
}


def synth(name: str, out: Path, *, subjects: int, reps: int, seed: int,
          classes: Sequence[str] | None = None) -> Path:
    """Write simulated dataset ``name`` to ``out`` (which must not exist or be empty), atomically.

    ``classes`` restricts the simulated classes (default: all of the dataset's). A registered simulated set's
    name (``service-sim``) writes its source format with the sizes given here.
    """
    if name not in SYNTH and name in SIM_DATASETS:
        name = SIM_DATASETS[name][0]
    if name not in SYNTH:
        raise ConfigError(f"no simulator for {name!r}{did_you_mean(name, SYNTH)} (simulators: {', '.join(SYNTH)})")
    if subjects < 1 or reps < 1:
        raise ConfigError(f"--subjects and --reps must be at least 1, got {subjects} and {reps}")
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"{out} exists and is not empty; choose a new folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        SYNTH[name](tmp, subjects, reps, seed, classes=None if classes is None else tuple(classes))
        (tmp / "SYNTHETIC.json").write_text(json.dumps(
            {"dataset": name, "subjects": subjects, "reps": reps, "seed": seed, "synth_version": synth_version(name),
             "note": "simulated by bench.sim; not real data"}, indent=2, sort_keys=True) + "\n")
        if out.exists():
            out.rmdir()
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


# The registered synthetic datasets: adapter of the real format, simulated at a size like the real set's.
SIM_DATASETS: dict[str, tuple[str, dict[str, int]]] = {
    "kard-sim": ("kard", {"subjects": 10, "reps": 3, "seed": 0}),
    "cad60-sim": ("cad60", {"subjects": 4, "reps": 2, "seed": 0}),
    "gestures-sim": ("gestures", {"subjects": 6, "reps": 2, "seed": 0}),
    # continuous takes of the same commands between command-free stretches: gesture spotting (bench spotting)
    "gestures-stream-sim": ("gesture-streams", {"subjects": 6, "reps": 3, "seed": 0}),
    "dance-sim": ("dance", {"subjects": 4, "reps": 1, "seed": 0}),
    "dlsam-sim": ("dlsam", {"subjects": 4, "reps": 1, "seed": 0}),
    "aistpp-sim": ("aistpp", {"subjects": 6, "reps": 2, "seed": 0}),
    # paper 003's own set: four persons; 3 takes each of the 7 classes (its size is not published)
    "service-sim": ("service", {"subjects": 4, "reps": 3, "seed": 0}),
}


def cached_synth(sim_name: str) -> Path:
    """The folder of registered synthetic dataset ``sim_name``, generated on first use under the cache.

    Generation holds a lock per set, so two processes asking for the same set on a cold cache (grid workers)
    generate it once: the second waits, then finds it. A line on stderr says that it is being generated.
    """
    import fcntl
    import sys
    import time

    source, params = SIM_DATASETS[sim_name]
    key = stable_hash([sim_name, source, params, synth_version(source)], n=None, default=None)
    base = cache_root() / "synth"
    out = base / f"{sim_name}-{key[:10]}"
    if (out / "SYNTHETIC.json").is_file():
        return out
    base.mkdir(parents=True, exist_ok=True)
    with open(base / f".{out.name}.lock", "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            if not (out / "SYNTHETIC.json").is_file():      # another process may have made it while we waited
                if out.exists():                            # an interrupted run's leftovers: start again
                    shutil.rmtree(out)
                for stale in base.glob(f".{out.name}.*"):   # temporaries of a killed generator (we hold the lock)
                    if stale.is_dir():
                        shutil.rmtree(stale, ignore_errors=True)
                t0 = time.perf_counter()
                print(f"generating simulated set {sim_name} (first use; cached in {out}) ...", file=sys.stderr,
                      flush=True)
                synth(source, out, **params)
                print(f"generated {sim_name} in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
    return out
