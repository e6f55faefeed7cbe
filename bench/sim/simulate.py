"""The simulator's public API: seeded episodes of every dataset's classes, and their rendering.

    from bench.sim.simulate import simulate_episodes, render_episode
    eps = simulate_episodes("kard", subjects=10, reps=3, seed=0)          # 540 KARD-like takes, kard15 layout
    frames, joints2d, boxes = render_episode(eps[0], seed=0)              # (T, 240, 320, 3) RGB, exact 2D truth

Each dataset has a default layout, sensor and population (:data:`DATASETS`): the Kinect datasets (kard, cad60,
service, gestures) get Kinect-like noise and NITE confidences in ``joints3d``/``confidence``, with the clean
truth in ``Episode.joints3d_true``; dance and dlsam are clean (motion capture). Every episode also carries
``angles`` (T, 4), the true hip and knee angles of paper 002 (left hip, right hip, left knee, right knee, degrees),
the camera / sensor (``Episode.camera``), and in ``meta`` the clean sim-skeleton joints (``sim_joints3d``
(T, 30, 3) metres), the camera's ``view`` (target, hfov) and the subject profile.

World frame: metres, Y up, floor at y = 0; the subject stands near the origin facing +Z, the sensor is on the
+Z axis looking back at it. Same arguments → identical arrays.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from bench.sim.body import SIM
from bench.sensors.kinect import KinectModel
from bench.sim.motions import CLASSES, DLSAM_CATEGORY, MOTIONS, generate
from bench.sim.render import Camera, render_people
from bench.sensors.streams import episode_rng
from bench.sim.subjects import SubjectProfile, sample_subjects
from bench.core.errors import ConfigError, MetricError
from bench.geometry.angles import hip_knee_specs, joint_angles
from bench.geometry.skeletons import LAYOUTS, convert
from bench.core.types import Episode, Skeleton

__all__ = ["DATASETS", "DatasetSim", "simulate_episodes", "simulate_command_takes", "render_episode", "rendered_episode", "episode_camera", "dataset_camera"]


@dataclass(frozen=True, slots=True)
class DatasetSim:
    """How one dataset is simulated."""

    layout: str                    # default joint layout of joints3d
    label: str                     # label key of the class name ("action", "gesture", "move")
    kinect: bool                   # whether joints3d passes through the Kinect model
    elderly_fraction: float        # share of elderly subjects
    distance: float                # metres, sensor to subject
    sensor_height: float           # metres
    target_height: float           # metres, where the sensor looks at the subject's axis
    tempos: tuple[str, ...] = ("normal",)   # tempos generated when tempo=None


DATASETS: dict[str, DatasetSim] = {
    # KARD: Kinect 2-3 m from 10 young subjects (paper 003); CAD-60 and paper 003's own set: NITE skeletons.
    "kard": DatasetSim("kard15", "action", True, 0.0, 2.7, 1.0, 0.9),
    "cad60": DatasetSim("cad60", "action", True, 0.0, 2.6, 1.1, 0.9),
    "service": DatasetSim("cad60", "action", True, 0.0, 3.0, 1.0, 0.9),
    # paper 002: elderly patients seated 2.5 m in front of the rollator's RGB-D sensors
    "gestures": DatasetSim("coco17", "gesture", True, 1.0, 2.5, 1.0, 0.7),
    # paper 000: self-built dance set, slow- and fast-paced music
    "dance": DatasetSim("coco17", "move", False, 0.0, 4.5, 1.2, 0.9, ("slow", "fast")),
    # paper 001: multi-camera ground truth, Unity Humanoid 18 joints
    "dlsam": DatasetSim("unity18", "action", False, 0.0, 4.0, 1.2, 0.9),
}


def _skeleton(layout: str) -> Skeleton:
    if layout == "sim":
        return SIM
    if layout not in LAYOUTS or layout not in SIM.maps:
        raise ConfigError(f"unknown layout {layout!r}; expected one of sim, {', '.join(LAYOUTS)}")
    return LAYOUTS[layout]


def _camera(cfg: DatasetSim, size: tuple[int, int] = (320, 240)) -> Camera:
    return Camera.look_at((0.0, cfg.sensor_height, cfg.distance), (0.0, cfg.target_height, 0.0), size=size)


def dataset_camera(dataset: str) -> Camera | None:
    """The camera every episode of simulated ``dataset`` is recorded and rendered with (None: not simulated)."""
    cfg = DATASETS.get(dataset)
    return None if cfg is None else _camera(cfg)


def simulate_episodes(dataset: str, *, subjects: int, reps: int, seed: int, fps: float = 30.0,
                      tempo: str | None = None, layout: str | None = None, kinect: bool | None = None,
                      elderly_fraction: float | None = None, classes: tuple[str, ...] | None = None,
                      kinect_model: KinectModel | None = None) -> list[Episode]:
    """Episodes for every class of ``dataset`` (see :data:`CLASSES`), ``subjects x reps`` takes per class.

    tempo: "slow" | "normal" | "fast"; None gives the dataset's tempos (dance: slow and fast, else normal).
    layout: joint layout of ``joints3d`` (a bench.geometry.skeletons name, or "sim"); None gives the dataset's default.
    kinect, elderly_fraction: override the dataset's sensor and population defaults.
    classes: a subset of the dataset's class names (default: all).
    Episode ids follow KARD's naming: ``a<class 01..>_s<subject>_e<rep>`` (+ ``_<tempo>`` for several tempos).
    """
    if dataset not in DATASETS:
        raise ConfigError(f"unknown simulated dataset {dataset!r}; expected one of {', '.join(DATASETS)}")
    if subjects < 1 or reps < 1:
        raise ConfigError(f"expected subjects >= 1 and reps >= 1, got subjects={subjects}, reps={reps}")
    if fps <= 0:
        raise ConfigError(f"expected fps > 0, got {fps}")
    cfg = DATASETS[dataset]
    tempos = cfg.tempos if tempo is None else (tempo,)
    if any(t not in ("slow", "normal", "fast") for t in tempos):
        raise ConfigError(f"tempo must be 'slow', 'normal' or 'fast', got {tempo!r}")
    names = CLASSES[dataset] if classes is None else tuple(classes)
    unknown = [c for c in names if c not in MOTIONS[dataset]]
    if unknown:
        raise ConfigError(f"unknown {dataset} classes {unknown}; expected some of {list(CLASSES[dataset])}")
    skel = _skeleton(layout or cfg.layout)
    use_kinect = cfg.kinect if kinect is None else kinect
    model = kinect_model or KinectModel()
    people = sample_subjects(subjects, seed, cfg.elderly_fraction if elderly_fraction is None else elderly_fraction)
    cam = _camera(cfg)
    try:
        specs = hip_knee_specs(skel)
    except MetricError:   # a layout without named hips and knees (the sim layout): no angles
        specs = None
    out: list[Episode] = []
    for name in names:
        ci = CLASSES[dataset].index(name)
        for subj in people:
            for r in range(reps):
                for tp in tempos:
                    eid = f"a{ci + 1:02d}_{subj.id}_e{r + 1:02d}" + (f"_{tp}" if len(tempos) > 1 else "")
                    out.append(_episode(dataset, cfg, name, subj, r, tp, eid, seed, fps, skel, use_kinect, model,
                                        cam, specs))
    return out


def simulate_command_takes(*, subjects: int, takes: int, seed: int, fps: float = 30.0,
                           idle_s: tuple[float, float] = (2.0, 6.0)) -> list[Episode]:
    """Continuous gesture takes (for spotting): per subject, ``takes`` recordings of the eight commands of paper
    002 in a random order between command-free stretches of ``idle_s`` seconds
    (:func:`bench.sim.motions.gestures.command_take`), clean mocap in the gesture set's layout. Each Episode is
    one whole take, ``meta["segments"]`` its ``(label, first frame, last frame)`` in order, covering every frame;
    ids ``<subject>_t<take>`` (the gesture format's video names)."""
    from bench.sim.motions.gestures import command_take

    if subjects < 1 or takes < 1:
        raise ConfigError(f"expected subjects >= 1 and takes >= 1, got subjects={subjects}, takes={takes}")
    cfg = DATASETS["gestures"]
    skel = _skeleton(cfg.layout)
    cam = _camera(cfg)
    specs = hip_knee_specs(skel)
    out = []
    for subj in sample_subjects(subjects, seed, cfg.elderly_fraction):
        for t in range(takes):
            eid = f"{subj.id}_t{t + 1:02d}"
            spec, segments = command_take(episode_rng(seed, f"gestures/{eid}", "order"), idle_s)
            ep = _episode("gestures", cfg, "take", subj, t, "normal", eid, seed, fps, skel, False, None, cam, specs,
                          spec=spec)
            out.append(dataclasses.replace(ep, labels={}, meta={**ep.meta, "segments": list(segments)}))
    return out


def _episode(dataset, cfg, name, subj: SubjectProfile, rep, tempo, eid, seed, fps, skel, use_kinect, model, cam,
             specs, spec=None) -> Episode:
    key = f"{dataset}/{eid}"
    rng = episode_rng(seed, key, "motion")
    position = tuple(rng.normal(0.0, 0.08, 2))
    facing = float(np.radians(rng.normal(0.0, 12.0)))      # performers face the sensor only roughly
    motion = generate(spec or MOTIONS[dataset][name], subj, rng, fps=fps, tempo=tempo, position=position,
                      facing=facing)
    sim = motion.joints                                                        # (T, 30, 3) metres
    true = sim.copy() if skel is SIM else convert(sim, SIM, skel.name)        # (T, J, 3) metres
    labels = {cfg.label: name, "tempo": tempo, "repetition": str(rep + 1)}
    if dataset == "dlsam":
        labels["category"] = DLSAM_CATEGORY[name]
    meta: dict[str, object] = {"sim_joints3d": sim, "view": {"target": [0.0, cfg.target_height, 0.0], "hfov": 58.5},
                               "subject_profile": subj.as_dict()}
    if name in CLASSES[dataset]:
        meta["class_index"] = CLASSES[dataset].index(name) + 1
    joints, conf, truth = true, None, None
    if use_kinect:
        joints, conf = model.observe(true, skel, sensor=cam.position, seed=seed, episode_id=key, forward=cam.R[2])
        truth = true
        meta["kinect"] = model.as_dict()
    angles = joint_angles(true, specs) if specs is not None else None
    return Episode(id=eid, dataset=dataset, subject=subj.id, fps=float(fps), skeleton=skel, labels=labels,
                   joints3d=joints, confidence=conf, angles=angles, synthetic=True, meta=meta, camera=cam,
                   joints3d_true=truth)


def episode_camera(ep: Episode, size: tuple[int, int] = (320, 240)) -> Camera:
    """The episode's sensor as a camera of ``size`` pixels (the same pose and field of view)."""
    view = ep.meta.get("view") if isinstance(ep.meta, Mapping) else None
    if ep.camera is None or not isinstance(view, Mapping):
        raise ConfigError(f"episode {ep.id!r} has no simulated camera; pass camera=")
    return Camera.look_at(ep.camera.position.tolist(), view["target"], size=size, hfov_deg=float(view["hfov"]))


_DISTRACTOR_MOTIONS = (("kard", "Walk"), ("dlsam", "talking"), ("cad60", "still"))


def _distractor(ep: Episode, k: int, seed: int, T: int) -> tuple[np.ndarray, float]:
    """A background person: walks across behind the subject, talks or stands; (T, 30, 3) sim joints."""
    rng = episode_rng(seed, ep.id, f"distractor{k}")
    subj = sample_subjects(1, int(rng.integers(0, 2**31)), 0.0)[0]
    ds, name = _DISTRACTOR_MOTIONS[int(rng.integers(0, len(_DISTRACTOR_MOTIONS)))]
    z = -rng.uniform(1.0, 3.0)
    if name == "Walk":
        side = rng.choice([-1.0, 1.0])
        pos, facing = (-side * 2.2, z), side * np.pi / 2
    else:
        pos, facing = (rng.uniform(-1.6, 1.6), z), rng.uniform(-0.7, 0.7)
    m = generate(MOTIONS[ds][name], subj, rng, fps=ep.fps, position=pos, facing=float(facing))
    idx = np.minimum(np.arange(T) + int(rng.integers(0, max(1, len(m.joints) // 3))), len(m.joints) - 1)
    return m.joints[idx], subj.stature


def render_episode(ep: Episode, camera: Camera | None = None, *, size: tuple[int, int] = (320, 240),
                   blur: bool = True, occlusion: int = 1, distractors: int = 1,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render a simulated episode.

    Returns frames (T, H, W, 3) uint8 RGB, joints2d (T, P, J, 3) x, y pixels and visibility {0, 1, 2} in the
    episode's layout (person 0 is the subject, then ``distractors`` background people; joints the layout has
    and the body lacks are NaN with visibility 0), and boxes (T, P, 4) x, y, w, h pixels (NaN when out of view).
    ``occlusion`` is the number of occluding objects placed over the subject.
    """
    sim = ep.meta.get("sim_joints3d") if isinstance(ep.meta, Mapping) else None
    if not isinstance(sim, np.ndarray):
        raise ConfigError(f"episode {ep.id!r} was not simulated (no meta['sim_joints3d']); cannot render it")
    if occlusion < 0 or distractors < 0:
        raise ConfigError(f"occlusion and distractors must be >= 0, got {occlusion}, {distractors}")
    cam = camera or episode_camera(ep, size)
    T = sim.shape[0]
    stature = float(ep.meta.get("subject_profile", {}).get("stature", 1.7))
    people, statures = [sim], [stature]
    for k in range(distractors):
        j, s = _distractor(ep, k, seed, T)
        people.append(j)
        statures.append(s)
    res = render_people(people, statures, cam, fps=ep.fps, rng=episode_rng(seed, ep.id, "render"), blur=blur,
                        occlusion=occlusion)
    idx = np.asarray(SIM.maps[ep.skeleton.name])
    j2d = res.joints2d[:, :, np.where(idx < 0, 0, idx)]                     # (T, P, J, 3)
    j2d[:, :, idx < 0] = (np.nan, np.nan, 0.0)
    return res.frames, j2d, res.boxes


def rendered_episode(ep: Episode, **options) -> Episode:
    """``ep`` with ``joints2d``, ``boxes``, ``track_ids`` and a ``frames`` reader from :func:`render_episode`."""
    frames, j2d, boxes = render_episode(ep, **options)
    P = j2d.shape[1]
    ids = np.where(np.isnan(boxes[..., 0]), -1, np.arange(P)[None, :])
    return dataclasses.replace(ep, joints2d=j2d, boxes=boxes, track_ids=ids, frames=lambda: frames)
