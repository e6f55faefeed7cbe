"""The simulator's kinematic skeleton: anthropometric bone lengths and vectorised forward kinematics.

Bone lengths are fractions of stature ``H`` from the Drillis & Contini (1966) segment table as reproduced by
Winter, *Biomechanics and Motor Control of Human Movement* (4th ed., 2009, Fig. 4.1): upper arm 0.186 H,
forearm 0.146 H, hand 0.108 H, thigh 0.245 H, shank 0.246 H, ankle height 0.039 H, foot length 0.152 H,
shoulder height 0.818 H, chin 0.870 H, hip (joint) height 0.530 H. Winter gives body *widths* (shoulders
0.259 H, hips 0.191 H); joint centres sit inside them, so the shoulder joints here are 0.250 H apart and the
hip joints 0.104 H apart (hip-joint spacing about 55% of bi-trochanteric width). Face points (eyes, ears,
nose) are placed on a head of 0.13 H (chin to vertex), enough for COCO's face keypoints.

Frames: the *body frame* has x to the subject's left, y up, z forward (right-handed). The world frame is metres,
Y up, floor at ``y = 0``. At rest (all angles zero) the subject stands upright, arms hanging, feet flat.

Joint rotations are Euler angles in radians, ``angles (T, J, 3)``, each joint with its own convention
(:data:`EULER`): ``"yxy"`` for shoulders and hips (plane of elevation, elevation, axial rotation, the ISB
shoulder convention, which has no gimbal lock for a raised arm) and ``"zxy"`` elsewhere. ``R_j`` rotates the
offsets of ``j``'s children; a joint's position is ``p[parent] + G[parent] @ offset``, ``G[j] = G[parent] R_j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.geometry.skeletons import BLAZEPOSE33, CAD60, COCO17, KARD15, MPII16, UNITY18
from bench.core.types import Skeleton

__all__ = ["SIM_JOINTS", "PARENTS", "EULER", "SIM", "Body", "make_body", "forward_kinematics", "rotation",
           "FOOT_CONTACTS", "HAND_CONTACTS"]

SIM_JOINTS: tuple[str, ...] = (
    "pelvis", "spine", "chest", "thorax", "upper_neck", "head", "head_top", "nose", "left_eye", "right_eye",
    "left_ear", "right_ear",
    "left_shoulder", "left_elbow", "left_wrist", "left_hand",
    "right_shoulder", "right_elbow", "right_wrist", "right_hand",
    "left_hip", "left_knee", "left_ankle", "left_heel", "left_toe",
    "right_hip", "right_knee", "right_ankle", "right_heel", "right_toe",
)
_I = {n: i for i, n in enumerate(SIM_JOINTS)}

_PARENT_NAMES = {
    "spine": "pelvis", "chest": "spine", "thorax": "chest", "upper_neck": "thorax", "head": "upper_neck",
    "head_top": "head", "nose": "head", "left_eye": "head", "right_eye": "head", "left_ear": "head",
    "right_ear": "head",
    "left_shoulder": "thorax", "left_elbow": "left_shoulder", "left_wrist": "left_elbow", "left_hand": "left_wrist",
    "right_shoulder": "thorax", "right_elbow": "right_shoulder", "right_wrist": "right_elbow",
    "right_hand": "right_wrist",
    "left_hip": "pelvis", "left_knee": "left_hip", "left_ankle": "left_knee", "left_heel": "left_ankle",
    "left_toe": "left_ankle",
    "right_hip": "pelvis", "right_knee": "right_hip", "right_ankle": "right_knee", "right_heel": "right_ankle",
    "right_toe": "right_ankle",
}
# (J,) parent index, -1 for the root; parents always precede children, so one forward pass is FK.
PARENTS: tuple[int, ...] = tuple(-1 if n == "pelvis" else _I[_PARENT_NAMES[n]] for n in SIM_JOINTS)
EULER: tuple[str, ...] = tuple("yxy" if n.endswith(("_shoulder", "_hip")) else "zxy" for n in SIM_JOINTS)

# Rest offsets from the parent in fractions of H, body frame (x left, y up, z forward). "t" = trunk/head
# segment (scaled by the torso ratio), "a" = arm, "l" = leg, "s" = shoulder breadth.
_OFFSETS: dict[str, tuple[tuple[float, float, float], str]] = {
    "spine": ((0.0, 0.100, -0.005), "t"), "chest": ((0.0, 0.090, 0.010), "t"), "thorax": ((0.0, 0.098, -0.005), "t"),
    "upper_neck": ((0.0, 0.052, 0.008), "t"), "head": ((0.0, 0.050, 0.005), "t"),
    "head_top": ((0.0, 0.080, -0.008), "t"), "nose": ((0.0, -0.006, 0.058), "t"),
    "left_eye": ((0.018, 0.012, 0.048), "t"), "right_eye": ((-0.018, 0.012, 0.048), "t"),
    "left_ear": ((0.043, 0.002, 0.0), "t"), "right_ear": ((-0.043, 0.002, 0.0), "t"),
    "left_shoulder": ((0.125, -0.010, -0.005), "s"), "right_shoulder": ((-0.125, -0.010, -0.005), "s"),
    "left_elbow": ((0.0, -0.186, 0.0), "a"), "right_elbow": ((0.0, -0.186, 0.0), "a"),
    "left_wrist": ((0.0, -0.146, 0.0), "a"), "right_wrist": ((0.0, -0.146, 0.0), "a"),
    "left_hand": ((0.0, -0.050, 0.0), "a"), "right_hand": ((0.0, -0.050, 0.0), "a"),  # palm centre, NITE "hand"
    "left_hip": ((0.052, 0.0, 0.0), "l"), "right_hip": ((-0.052, 0.0, 0.0), "l"),
    "left_knee": ((0.0, -0.245, 0.0), "l"), "right_knee": ((0.0, -0.245, 0.0), "l"),
    "left_ankle": ((0.0, -0.246, 0.0), "l"), "right_ankle": ((0.0, -0.246, 0.0), "l"),
    "left_heel": ((0.0, -0.029, -0.037), "l"), "right_heel": ((0.0, -0.029, -0.037), "l"),
    "left_toe": ((0.0, -0.029, 0.115), "l"), "right_toe": ((0.0, -0.029, 0.115), "l"),
}
_HIP_HEIGHT = 0.530   # Winter: greater trochanter height; the pelvis (root) sits at hip-joint height
_ANKLE_HEIGHT = 0.039
SOLE = 0.010          # heel and toe points sit this fraction of H above the sole

FOOT_CONTACTS: tuple[int, ...] = tuple(_I[n] for n in ("left_heel", "left_toe", "right_heel", "right_toe"))
HAND_CONTACTS: tuple[int, ...] = tuple(_I[n] for n in ("left_hand", "right_hand"))


def _map(target: Skeleton, names: dict[str, str]) -> tuple[int, ...]:
    """``maps[target]``: for each joint of ``target`` the sim index of the named counterpart (-1 for none)."""
    return tuple(_I[names[j]] if names.get(j) else -1 for j in target.joints)


_COCO = {n: n for n in COCO17.joints}
_MPII = {"r_ankle": "right_ankle", "r_knee": "right_knee", "r_hip": "right_hip", "l_hip": "left_hip",
         "l_knee": "left_knee", "l_ankle": "left_ankle", "pelvis": "pelvis", "thorax": "thorax",
         "upper_neck": "upper_neck", "head_top": "head_top", "r_wrist": "right_wrist", "r_elbow": "right_elbow",
         "r_shoulder": "right_shoulder", "l_shoulder": "left_shoulder", "l_elbow": "left_elbow",
         "l_wrist": "left_wrist"}
# NITE: NECK is the neck base between the shoulders, TORSO the mid-trunk, HAND the palm, FOOT at the ankle
# (bench.geometry.skeletons maps FOOT to the COCO ankle too, so conversions through either path agree).
_NITE = {"HEAD": "head", "NECK": "thorax", "TORSO": "spine", "LEFT_SHOULDER": "left_shoulder",
         "LEFT_ELBOW": "left_elbow", "RIGHT_SHOULDER": "right_shoulder", "RIGHT_ELBOW": "right_elbow",
         "LEFT_HIP": "left_hip", "LEFT_KNEE": "left_knee", "RIGHT_HIP": "right_hip", "RIGHT_KNEE": "right_knee",
         "LEFT_HAND": "left_hand", "RIGHT_HAND": "right_hand", "LEFT_FOOT": "left_ankle", "RIGHT_FOOT": "right_ankle"}
_KARD = {"Head": "head", "Neck": "thorax", "RightShoulder": "right_shoulder", "RightElbow": "right_elbow",
         "RightHand": "right_hand", "LeftShoulder": "left_shoulder", "LeftElbow": "left_elbow",
         "LeftHand": "left_hand", "Torso": "spine", "RightHip": "right_hip", "RightKnee": "right_knee",
         "RightFoot": "right_ankle", "LeftHip": "left_hip", "LeftKnee": "left_knee", "LeftFoot": "left_ankle"}
# Unity Humanoid bones at their proximal joint: Neck bone at the neck base, Head bone at the top of the neck.
_UNITY = {"Hips": "pelvis", "Chest": "chest", "Neck": "thorax", "Head": "upper_neck",
          "LeftUpperArm": "left_shoulder", "LeftLowerArm": "left_elbow", "LeftHand": "left_wrist",
          "RightUpperArm": "right_shoulder", "RightLowerArm": "right_elbow", "RightHand": "right_wrist",
          "LeftUpperLeg": "left_hip", "LeftLowerLeg": "left_knee", "LeftFoot": "left_ankle", "LeftToes": "left_toe",
          "RightUpperLeg": "right_hip", "RightLowerLeg": "right_knee", "RightFoot": "right_ankle",
          "RightToes": "right_toe"}
# BlazePose: no finger, inner/outer eye or mouth points in the sim body; those stay -1.
_BLAZE = {**_COCO, "left_heel": "left_heel", "right_heel": "right_heel", "left_foot_index": "left_toe",
          "right_foot_index": "right_toe"}

_EDGE_NAMES = [(c, p) for c, p in _PARENT_NAMES.items()
               if c not in ("nose", "left_eye", "right_eye", "left_ear", "right_ear", "head_top")]
_FLIPS = tuple((i, _I["right_" + n[5:]]) for i, n in enumerate(SIM_JOINTS) if n.startswith("left_"))

SIM = Skeleton(
    name="sim",
    joints=SIM_JOINTS,
    edges=tuple((_I[p], _I[c]) for c, p in _EDGE_NAMES),
    flip_pairs=_FLIPS,
    maps={"coco17": _map(COCO17, _COCO), "mpii16": _map(MPII16, _MPII), "cad60": _map(CAD60, _NITE),
          "kard15": _map(KARD15, _KARD), "unity18": _map(UNITY18, _UNITY), "blazepose33": _map(BLAZEPOSE33, _BLAZE),
          "sim": tuple(range(len(SIM_JOINTS)))},
    root=(_I["pelvis"],),
)


@dataclass(frozen=True, slots=True, eq=False)
class Body:
    """One subject's rest skeleton."""

    stature: float              # metres, floor to vertex at rest
    offsets: np.ndarray         # (J, 3) metres, rest offset of each joint from its parent, body frame
    hip_height: float           # metres, pelvis (root) height above the floor at rest

    def bone_lengths(self) -> dict[str, float]:
        """Metres, ``{child joint name: distance to its parent}``."""
        return {SIM_JOINTS[j]: float(np.linalg.norm(self.offsets[j])) for j in range(1, len(SIM_JOINTS))}


def make_body(stature: float, *, arm_ratio: float = 1.0, leg_ratio: float = 1.0, shoulder_ratio: float = 1.0) -> Body:
    """A body of ``stature`` metres; ratios scale arms, legs and shoulder breadth relative to the table.

    The trunk and head absorb the leg ratio so that the standing height stays exactly ``stature``.
    """
    if not (0.5 < stature < 2.5):
        raise ValueError(f"expected a stature in metres between 0.5 and 2.5, got {stature}")
    legs = _HIP_HEIGHT * leg_ratio
    torso_ratio = (1.0 - legs) / (1.0 - _HIP_HEIGHT)
    scale = {"t": torso_ratio, "a": arm_ratio, "l": leg_ratio, "s": shoulder_ratio * torso_ratio}
    off = np.zeros((len(SIM_JOINTS), 3))
    for name, (vec, kind) in _OFFSETS.items():
        off[_I[name]] = np.asarray(vec) * scale[kind] * stature
    return Body(stature=float(stature), offsets=off, hip_height=float(legs * stature))


def _axis_rot(axis: str, a: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations by ``a`` radians about the named axis (right-hand rule)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    if axis == "x":
        m = (o, z, z, z, c, -s, z, s, c)
    elif axis == "y":
        m = (c, z, s, z, o, z, -s, z, c)
    else:
        m = (c, -s, z, s, c, z, z, z, o)
    return np.stack(m, axis=-1).reshape(*a.shape, 3, 3)


def rotation(angles: np.ndarray, order: str) -> np.ndarray:
    """``R = R_{order[0]}(a0) R_{order[1]}(a1) R_{order[2]}(a2)`` for ``angles (..., 3)`` radians → (..., 3, 3)."""
    a = np.asarray(angles, dtype=float)
    return _axis_rot(order[0], a[..., 0]) @ _axis_rot(order[1], a[..., 1]) @ _axis_rot(order[2], a[..., 2])


def forward_kinematics(body: Body, angles: np.ndarray, root_pos: np.ndarray, root_rot: np.ndarray) -> np.ndarray:
    """World joint positions ``(T, J, 3)`` metres.

    angles:   (T, J, 3) radians, per-joint Euler angles in the convention of :data:`EULER` (root row unused)
    root_pos: (T, 3) metres, world position of the pelvis
    root_rot: (T, 3) radians, (yaw about world Y, pitch about the body x, roll about the body z):
              ``R_root = R_y(yaw) R_x(pitch) R_z(roll)``; yaw 0 faces world +Z.
    """
    angles = np.asarray(angles, dtype=float)
    T, J = angles.shape[:2]
    if J != len(SIM_JOINTS):
        raise ValueError(f"expected angles of shape (T, {len(SIM_JOINTS)}, 3), got {angles.shape}")
    glob = np.empty((T, J, 3, 3))
    pos = np.empty((T, J, 3))
    glob[:, 0] = rotation(np.asarray(root_rot, dtype=float), "yxz")
    pos[:, 0] = root_pos
    for j in range(1, J):
        p = PARENTS[j]
        pos[:, j] = pos[:, p] + glob[:, p] @ body.offsets[j]
        glob[:, j] = glob[:, p] @ rotation(angles[:, j], EULER[j])
    return pos
