"""One take of a motion as a real performer gives it: :func:`generate` runs a primitive and adds speed,
amplitude about the rest pose, handedness by mirroring, a random time warp, idle lead-in and lead-out, posture
offsets, slow drift, and, for elderly subjects, a stoop and a tremor."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.sim.body import EULER, SIM, SIM_JOINTS, forward_kinematics
from bench.sim.motions.primitives import JOINT, MotionSpec, Pose
from bench.sim.subjects import SubjectProfile

__all__ = ["Motion", "generate"]


@dataclass(frozen=True, slots=True, eq=False)
class Motion:
    """One generated take, ready for forward kinematics."""

    angles: np.ndarray       # (T, J, 3) radians, sim skeleton, body.EULER conventions
    root_pos: np.ndarray     # (T, 3) metres, world, pelvis
    root_rot: np.ndarray     # (T, 3) radians, (yaw, pitch, roll)
    joints: np.ndarray       # (T, J, 3) metres, world positions of the sim joints


_TEMPO = {"slow": 1.5, "normal": 1.0, "fast": 0.67}
_UPPER = [JOINT[n] for n in SIM_JOINTS if n.endswith(("shoulder", "elbow", "wrist")) or n in ("spine", "chest",
                                                                                                "upper_neck", "head")]
# hinge joints (elbow, wrist) vary in flexion only
_NOISE_MASK = np.array([[0.0, 1.0, 0.0] if SIM_JOINTS[j].endswith(("elbow", "wrist")) else [1.0, 1.0, 1.0]
                        for j in _UPPER])
_FLIP = np.arange(len(SIM_JOINTS))
for _a, _b in SIM.flip_pairs:
    _FLIP[_a], _FLIP[_b] = _b, _a
_MIRROR_SIGN = np.array([[1.0 if ax == "x" else -1.0 for ax in order] for order in EULER])  # (J, 3)


def _mirror(p: Pose) -> None:
    """Left-handed performance: swap sides, negate rotations about y and z (reflection x → -x)."""
    p.ang = p.ang[:, _FLIP] * _MIRROR_SIGN
    p.rot[:, 0] *= -1
    p.rot[:, 2] *= -1
    p.off[:, 0] *= -1


def generate(spec: MotionSpec, subject: SubjectProfile, rng: np.random.Generator, *, fps: float = 30.0,
             tempo: str = "normal", position: tuple[float, float] = (0.0, 0.0), facing: float = 0.0) -> Motion:
    """One take of ``spec`` by ``subject``, world frame (metres, Y up, floor at 0).

    ``position`` is the nominal (x, z) of the pelvis and ``facing`` the yaw in radians (0 faces world +Z).
    """
    if tempo not in _TEMPO:
        raise ValueError(f"tempo must be one of {', '.join(_TEMPO)}, got {tempo!r}")
    # The performer's own way of doing this class, the same in every repetition (style), then take-to-take
    # variation on top: speed, idle lead-in and lead-out, a monotone time warp, excursion, posture.
    style = np.random.default_rng([subject.style_seed, *spec.name.encode()])
    speed = subject.speed * float(np.clip(style.normal(1.0, 0.08) * rng.normal(1.0, 0.05), 0.75, 1.3))
    dur = spec.duration / speed * (_TEMPO[tempo] if spec.rhythmic else 1.0)
    pre, post = rng.uniform(0.2, 1.0, 2)
    T = max(2, int(round((pre + dur + post) * fps)))
    t = np.arange(T) / fps
    u = np.clip((t - pre) / dur, 0.0, 1.0)
    warp = float(np.clip(style.uniform(-0.3, 0.3) + rng.uniform(-0.1, 0.1), -0.4, 0.4))
    u = u + warp * np.sin(2 * np.pi * u) / (2 * np.pi)                        # monotone: |warp| < 1
    body = subject.body()
    p = Pose(u, subject.stature)
    rest = p.ang.copy()
    spec.build(p, u, rng)
    amp = subject.amplitude * float(np.clip(rng.normal(1.0, 0.06), 0.85, 1.15))
    gain = np.ones((len(SIM_JOINTS), 1))
    gain[_UPPER] = np.clip(style.normal(1.0, 0.15, (len(_UPPER), 1)), 0.6, 1.4)   # per-joint excursion style
    p.ang = rest + amp * gain * (p.ang - rest)
    p.off *= np.array([amp, amp, 1.0 if spec.name in ("Coming", "Going") else amp])
    p.rot[:, 1:] *= amp
    # Posture offsets and slow drift: no two takes hold a pose identically.
    p.ang[:, _UPPER] += (style.normal(0.0, 5.0, (len(_UPPER), 3)) + rng.normal(0.0, 3.0, (len(_UPPER), 3))) * _NOISE_MASK
    for _ in range(2):
        f, ph = rng.uniform(0.1, 0.5), rng.uniform(0, 2 * np.pi, (len(_UPPER), 3))
        p.ang[:, _UPPER] += 2.0 * np.sin(2 * np.pi * f * t[:, None, None] + ph) * _NOISE_MASK
    if subject.elderly:
        p.ang[:, [JOINT["spine"], JOINT["chest"]], 1] += subject.stoop / 2
        p.ang[:, [JOINT["upper_neck"], JOINT["head"]], 1] -= subject.stoop / 3
        for s in ("left", "right"):
            p.ang[:, JOINT[f"{s}_knee"], 1] += subject.stoop * 0.4
            p.ang[:, JOINT[f"{s}_hip"], 1] -= subject.stoop * 0.3
    if subject.handedness == "left":
        _mirror(p)
    p.finish_ankles()
    ang = np.radians(p.ang)
    if subject.tremor_hz > 0:
        # an angular tremor at elbow and wrist of ~tremor_amp at the hand (lever: forearm + hand)
        lever = float(np.linalg.norm(body.offsets[JOINT["left_wrist"]])
                      + np.linalg.norm(body.offsets[JOINT["left_hand"]]))
        for s in ("left", "right"):
            ph = rng.uniform(0, 2 * np.pi, 2)
            fm = subject.tremor_hz * (1 + 0.05 * np.sin(2 * np.pi * 0.3 * t + ph[1]))
            tr = subject.tremor_amp / lever * np.sin(2 * np.pi * np.cumsum(fm) / fps + ph[0])
            ang[:, JOINT[f"{s}_elbow"], 1] += tr
            ang[:, JOINT[f"{s}_wrist"], 2] += 0.7 * tr
    yaw0 = facing
    rot = np.radians(p.rot)
    rot[:, 0] += yaw0
    c, s = np.cos(yaw0), np.sin(yaw0)
    off = p.off.copy()
    root = np.stack([position[0] + c * off[:, 0] + s * off[:, 2], np.zeros(T),
                     position[1] - s * off[:, 0] + c * off[:, 2]], -1)
    joints = forward_kinematics(body, ang, root, rot)
    # Rest on the floor: the lowest contact point sits on its sole; lift (jumps) comes on top.
    lowest = joints[:, list(p.contacts), 1].min(axis=1) - 0.010 * subject.stature
    shift = -lowest + off[:, 1]
    joints[..., 1] += shift[:, None]
    root[:, 1] = shift
    return Motion(angles=ang, root_pos=root, root_rot=rot, joints=joints)
