"""Joint layouts as data, and conversion between them.

``Skeleton.maps["coco17"][k]`` is the index, in the layout itself, of COCO joint ``k`` (-1: no counterpart).
Where a layout has no exact counterpart the nearest anatomical point stands in, and the comment says so
(Kinect "hand" for the COCO wrist, "foot" for the ankle): tables that compare across layouts must say so too.
"""

from __future__ import annotations

import numpy as np

from bench.core.errors import ConfigError, MethodError
from bench.core.types import Skeleton

__all__ = ["upper_body_joints", "FUSION_UPPER", "root_relative", "COCO17", "MPII16", "CAD60", "KARD15", "UNITY18", "BLAZEPOSE33", "POSETRACK17", "LAYOUTS",
           "FUSION_UPPER_COCO17", "get_skeleton", "convert", "coco17_to_layout", "trained_to_layout", "retarget", "RETARGETS"]

_COCO_NAMES = ("nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
               "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
               "right_knee", "left_ankle", "right_ankle")
# COCO's category skeleton, 1-based in the annotation file.
_COCO_EDGES_1 = ((16, 14), (14, 12), (17, 15), (15, 13), (12, 13), (6, 12), (7, 13), (6, 7), (6, 8), (7, 9),
                 (8, 10), (9, 11), (2, 3), (1, 2), (1, 3), (2, 4), (3, 5), (4, 6), (5, 7))
# pycocotools Params.setKpParams kpt_oks_sigmas.
_COCO_SIGMAS = tuple(s / 10.0 for s in (.26, .25, .25, .35, .35, .79, .79, .72, .72, .62, .62, 1.07, 1.07,
                                        .87, .87, .89, .89))


def _pairs_by_name(names: tuple[str, ...]) -> tuple[tuple[int, int], ...]:
    """Left/right flip pairs found by name (left_x with right_x, LeftX with RightX)."""
    pairs = []
    for i, n in enumerate(names):
        for lo, ro in (("left_", "right_"), ("Left", "Right"), ("LEFT_", "RIGHT_")):
            if n.startswith(lo) and n.replace(lo, ro, 1) in names:
                pairs.append((i, names.index(n.replace(lo, ro, 1))))
    return tuple(pairs)


def _edges(names: tuple[str, ...], pairs: tuple[tuple[str, str], ...]) -> tuple[tuple[int, int], ...]:
    return tuple((names.index(a), names.index(b)) for a, b in pairs)


COCO17 = Skeleton(
    name="coco17",
    joints=_COCO_NAMES,
    edges=tuple((a - 1, b - 1) for a, b in _COCO_EDGES_1),
    flip_pairs=_pairs_by_name(_COCO_NAMES),
    sigmas=_COCO_SIGMAS,
    maps={"coco17": tuple(range(17))},
    root=(11, 12),  # mid-hip
)

_MPII_NAMES = ("r_ankle", "r_knee", "r_hip", "l_hip", "l_knee", "l_ankle", "pelvis", "thorax", "upper_neck",
               "head_top", "r_wrist", "r_elbow", "r_shoulder", "l_shoulder", "l_elbow", "l_wrist")
MPII16 = Skeleton(
    name="mpii16",
    joints=_MPII_NAMES,
    edges=((0, 1), (1, 2), (2, 6), (3, 6), (3, 4), (4, 5), (6, 7), (7, 8), (8, 9), (10, 11), (11, 12), (12, 7),
           (7, 13), (13, 14), (14, 15)),
    flip_pairs=((0, 5), (1, 4), (2, 3), (10, 15), (11, 14), (12, 13)),
    maps={"coco17": (-1, -1, -1, -1, -1, 13, 12, 14, 11, 15, 10, 3, 2, 4, 1, 5, 0)},
    root=(6,),  # pelvis
)

# CAD-60, NITE order as in the author's readData.cpp (joints 1-15 there).
_CAD60_NAMES = ("HEAD", "NECK", "TORSO", "LEFT_SHOULDER", "LEFT_ELBOW", "RIGHT_SHOULDER", "RIGHT_ELBOW",
                "LEFT_HIP", "LEFT_KNEE", "RIGHT_HIP", "RIGHT_KNEE", "LEFT_HAND", "RIGHT_HAND", "LEFT_FOOT",
                "RIGHT_FOOT")
CAD60 = Skeleton(
    name="cad60",
    joints=_CAD60_NAMES,
    edges=_edges(_CAD60_NAMES, (("HEAD", "NECK"), ("NECK", "TORSO"), ("NECK", "LEFT_SHOULDER"),
                                ("LEFT_SHOULDER", "LEFT_ELBOW"), ("LEFT_ELBOW", "LEFT_HAND"),
                                ("NECK", "RIGHT_SHOULDER"), ("RIGHT_SHOULDER", "RIGHT_ELBOW"),
                                ("RIGHT_ELBOW", "RIGHT_HAND"), ("TORSO", "LEFT_HIP"), ("LEFT_HIP", "LEFT_KNEE"),
                                ("LEFT_KNEE", "LEFT_FOOT"), ("TORSO", "RIGHT_HIP"), ("RIGHT_HIP", "RIGHT_KNEE"),
                                ("RIGHT_KNEE", "RIGHT_FOOT"))),
    flip_pairs=_pairs_by_name(_CAD60_NAMES),
    # hand stands in for the wrist and foot for the ankle
    maps={"coco17": (-1, -1, -1, -1, -1, 3, 5, 4, 6, 11, 12, 7, 9, 8, 10, 13, 14)},
    root=(7, 9),  # mid-hip (TORSO sits higher, at the spine)
)

# KARD, line order within a frame block as in the dataset's readme.
_KARD_NAMES = ("Head", "Neck", "RightShoulder", "RightElbow", "RightHand", "LeftShoulder", "LeftElbow",
               "LeftHand", "Torso", "RightHip", "RightKnee", "RightFoot", "LeftHip", "LeftKnee", "LeftFoot")
KARD15 = Skeleton(
    name="kard15",
    joints=_KARD_NAMES,
    edges=_edges(_KARD_NAMES, (("Head", "Neck"), ("Neck", "Torso"), ("Neck", "RightShoulder"),
                               ("RightShoulder", "RightElbow"), ("RightElbow", "RightHand"),
                               ("Neck", "LeftShoulder"), ("LeftShoulder", "LeftElbow"), ("LeftElbow", "LeftHand"),
                               ("Torso", "RightHip"), ("RightHip", "RightKnee"), ("RightKnee", "RightFoot"),
                               ("Torso", "LeftHip"), ("LeftHip", "LeftKnee"), ("LeftKnee", "LeftFoot"))),
    flip_pairs=_pairs_by_name(_KARD_NAMES),
    maps={"coco17": (-1, -1, -1, -1, -1, 5, 2, 6, 3, 7, 4, 12, 9, 13, 10, 14, 11)},
    root=(9, 12),  # mid-hip
)

# The 18 Unity Humanoid bones of the D-LSAM release; a bone's position is its proximal joint
# (UpperArm = shoulder, LowerArm = elbow, Hand = wrist, UpperLeg = hip, LowerLeg = knee, Foot = ankle).
_UNITY_NAMES = ("Hips", "Chest", "Neck", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand", "RightUpperArm",
                "RightLowerArm", "RightHand", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToes",
                "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToes")
UNITY18 = Skeleton(
    name="unity18",
    joints=_UNITY_NAMES,
    edges=_edges(_UNITY_NAMES, (("Hips", "Chest"), ("Chest", "Neck"), ("Neck", "Head"), ("Chest", "LeftUpperArm"),
                                ("LeftUpperArm", "LeftLowerArm"), ("LeftLowerArm", "LeftHand"),
                                ("Chest", "RightUpperArm"), ("RightUpperArm", "RightLowerArm"),
                                ("RightLowerArm", "RightHand"), ("Hips", "LeftUpperLeg"),
                                ("LeftUpperLeg", "LeftLowerLeg"), ("LeftLowerLeg", "LeftFoot"),
                                ("LeftFoot", "LeftToes"), ("Hips", "RightUpperLeg"),
                                ("RightUpperLeg", "RightLowerLeg"), ("RightLowerLeg", "RightFoot"),
                                ("RightFoot", "RightToes"))),
    flip_pairs=_pairs_by_name(_UNITY_NAMES),
    maps={"coco17": (-1, -1, -1, -1, -1, 4, 7, 5, 8, 6, 9, 10, 14, 11, 15, 12, 16)},
    root=(0,),  # Hips, the root D-LSAM centres every stream on
)

_BLAZE_NAMES = ("nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
                "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder",
                "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_pinky",
                "right_pinky", "left_index", "right_index", "left_thumb", "right_thumb", "left_hip", "right_hip",
                "left_knee", "right_knee", "left_ankle", "right_ankle", "left_heel", "right_heel",
                "left_foot_index", "right_foot_index")
BLAZEPOSE33 = Skeleton(
    name="blazepose33",
    joints=_BLAZE_NAMES,
    edges=((11, 12), (11, 13), (13, 15), (12, 14), (14, 16), (11, 23), (12, 24), (23, 24), (23, 25), (25, 27),
           (24, 26), (26, 28), (27, 29), (29, 31), (28, 30), (30, 32), (0, 2), (0, 5), (2, 7), (5, 8)),
    flip_pairs=_pairs_by_name(_BLAZE_NAMES),
    maps={"coco17": (0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28)},
    root=(23, 24),  # mid-hip
)

# PoseTrack 2017/2018: COCO's limbs with head_bottom / head_top in place of the eyes.
_PT_NAMES = ("nose", "head_bottom", "head_top", "left_ear", "right_ear") + COCO17.joints[5:]
POSETRACK17 = Skeleton(
    name="posetrack17",
    joints=_PT_NAMES,
    edges=COCO17.edges,   # the category skeleton in the files is COCO's, 1-based, on these indices
    flip_pairs=tuple((a, b) for a, b in COCO17.flip_pairs if a >= 3),
    # mmpose's posetrack18 dataset config reuses the COCO sigmas (head_bottom / head_top take the eyes')
    sigmas=COCO17.sigmas,
    maps={
        "posetrack17": tuple(range(17)),
        # COCO-17: nose and ears coincide; the eyes have no PoseTrack counterpart
        "coco17": (0, -1, -1, 3, 4, *range(5, 17)),
        # MPII-16: head_bottom is MPII's upper_neck; pelvis and thorax have no counterpart
        "mpii16": (16, 14, 12, 11, 13, 15, -1, -1, 1, 2, 10, 8, 6, 5, 7, 9),
    },
    root=(11, 12),
)


LAYOUTS: dict[str, Skeleton] = {s.name: s for s in (COCO17, MPII16, CAD60, KARD15, UNITY18, BLAZEPOSE33,
                                                    POSETRACK17)}

# The upper body a VR headset tracks, in COCO-17 indices: head, arms and hips, like the first ten
# Unity bones (Hips .. RightHand) that IOBT supplies in the D-LSAM release.
FUSION_UPPER_COCO17: tuple[int, ...] = tuple(range(13))
FUSION_UPPER: dict[str, tuple[int, ...]] = {
    "coco17": FUSION_UPPER_COCO17,
    "unity18": tuple(range(10)),                  # Hips, Chest, Neck, Head and both arms
    "posetrack17": tuple(range(13)),
    "blazepose33": tuple(range(25)),              # face, arms, hands and hips
}


def upper_body_joints(skeleton: Skeleton) -> tuple[int, ...]:
    """The joints a headset's upper-body tracker sees in ``skeleton`` (head, arms, hips)."""
    if skeleton.name not in FUSION_UPPER:
        raise ConfigError(f"no upper-body joint set for layout {skeleton.name!r} (have: {', '.join(FUSION_UPPER)})")
    return FUSION_UPPER[skeleton.name]


def get_skeleton(name: str) -> Skeleton:
    try:
        return LAYOUTS[name]
    except KeyError:
        raise ConfigError(f"unknown skeleton layout {name!r}; expected one of {', '.join(LAYOUTS)}") from None


def convert(points: np.ndarray, source: Skeleton, target: str) -> np.ndarray:
    """Re-order ``points (..., J_source, C)`` into layout ``target``; joints with no counterpart become NaN."""
    if target not in source.maps:
        raise ConfigError(f"skeleton {source.name!r} has no map to {target!r} (maps: {', '.join(source.maps)})")
    if points.shape[-2] != source.num_joints:
        raise ConfigError(f"expected {source.num_joints} joints of layout {source.name!r} on axis -2, "
                          f"got shape {points.shape}")
    idx = np.asarray(source.maps[target])
    out = points[..., np.where(idx < 0, 0, idx), :].astype(float, copy=True)
    out[..., idx < 0, :] = np.nan
    return out


def root_relative(points: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """``points (..., J, 3)`` minus the skeleton's root (the mean of its root joints), per pose."""
    if not skeleton.root:
        raise ConfigError(f"skeleton {skeleton.name!r} declares no root joints")
    return points - points[..., list(skeleton.root), :].mean(axis=-2, keepdims=True)


def coco17_to_layout(coco: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """``coco (..., 17, 3)`` (x, y, score) of a COCO-17 predictor in ``skeleton``'s joint order, through the
    layout's ``maps["coco17"]``; joints without a COCO counterpart get NaN x, y and score 0."""
    if skeleton.name == "coco17":
        return coco.copy()
    if "coco17" not in skeleton.maps:
        raise ConfigError(f"a COCO-17 predictor cannot fill layout {skeleton.name!r}: it has no map to coco17 "
                          f"(maps: {', '.join(skeleton.maps) or 'none'})")
    out = np.full(coco.shape[:-2] + (skeleton.num_joints, coco.shape[-1]), np.nan)
    out[..., 2] = 0.0
    for k, li in enumerate(skeleton.maps["coco17"]):   # li: index in the layout of COCO joint k
        if li >= 0:
            out[..., li, :] = coco[..., k, :]
    return out


def trained_to_layout(joints: np.ndarray, trained: str, skeleton: Skeleton, *, method: str, where: str,
                      kind: str = "model") -> np.ndarray:
    """Keypoints ``(..., J, 3)`` a ``method`` outputs in its ``trained`` layout, in ``skeleton``'s: unchanged where
    the two agree, through :func:`coco17_to_layout` from COCO-17; any other pair is an error naming the method,
    ``where`` (the episode) and the ``kind`` of model."""
    if skeleton.name == trained:
        return joints
    if trained != "coco17":
        raise MethodError(f"{method}: trained on layout {trained!r}, {where} is {skeleton.name!r}; only a COCO-17 "
                          f"{kind} maps to other layouts")
    return coco17_to_layout(joints, skeleton)


def _up_axis(points: np.ndarray, shoulders: list[int], ankles: list[int]) -> np.ndarray:
    """The unit vertical of a sequence ``(T, J, 3)``: the world axis along which the shoulders sit highest above
    the ankles on average (datasets state Y up or Z up; this reads it from the data)."""
    d = np.nanmean(points[:, shoulders].mean(axis=1) - points[:, ankles].mean(axis=1), axis=0)   # (3,)
    axis = int(np.nanargmax(np.abs(d)))
    up = np.zeros(3)
    up[axis] = np.sign(d[axis]) or 1.0
    return up


def _coco17_to_unity18(p: np.ndarray) -> np.ndarray:
    """COCO-17 3D joints ``(T, 17, 3)`` metres -> the 18 Unity Humanoid bones of the D-LSAM release.

    Paper 001 converts AIST++ to Unity Humanoid before pre-training ("a proprietary algorithm"); AIST++'s
    keypoints3d are COCO-17, so the bones COCO has no point for are placed by rule:
    Hips = the hip joints' midpoint; Neck (the neck base) = the shoulders' midpoint; Chest two thirds of the
    way from Hips to Neck; Head (the top of the neck) halfway from Neck to the ears' midpoint; Toes (the ball
    of the foot) ahead of the ankle by 0.46 and below it by 0.12 shank lengths, along the pelvis's forward
    direction on the ground plane (Winter's segment proportions: foot 0.152 H, shank 0.246 H, ankle height
    0.039 H). The forward sign is the one the nose agrees with over the sequence.
    """
    c = {n: i for i, n in enumerate(_COCO_NAMES)}
    g = lambda n: p[:, c[n]]                                              # noqa: E731 - (T, 3)
    hips = 0.5 * (g("left_hip") + g("right_hip"))
    neck = 0.5 * (g("left_shoulder") + g("right_shoulder"))
    up = _up_axis(p, [c["left_shoulder"], c["right_shoulder"]], [c["left_ankle"], c["right_ankle"]])
    fwd = np.cross(up, g("left_hip") - g("right_hip"))                   # (T, 3), horizontal
    fwd /= np.linalg.norm(fwd, axis=1, keepdims=True).clip(1e-9)
    face = g("nose") - 0.5 * (g("left_ear") + g("right_ear"))
    if np.nansum(np.einsum("tc,tc->t", fwd, face)) < 0:
        fwd = -fwd
    out = np.empty((p.shape[0], 18, 3))
    out[:, 0], out[:, 1], out[:, 2] = hips, hips + (2.0 / 3.0) * (neck - hips), neck
    out[:, 3] = neck + 0.5 * (0.5 * (g("left_ear") + g("right_ear")) - neck)
    for side, base in (("left", 4), ("right", 7)):
        out[:, base], out[:, base + 1], out[:, base + 2] = g(f"{side}_shoulder"), g(f"{side}_elbow"), g(f"{side}_wrist")
    for side, base in (("left", 10), ("right", 14)):
        knee, ankle = g(f"{side}_knee"), g(f"{side}_ankle")
        shank = np.linalg.norm(knee - ankle, axis=1, keepdims=True)
        out[:, base], out[:, base + 1], out[:, base + 2] = g(f"{side}_hip"), knee, ankle
        out[:, base + 3] = ankle + shank * (0.46 * fwd - 0.12 * up)
    return out


# (source layout, target layout) -> function on (T, J_source, 3) joints3d, for training on one dataset's
# layout and testing on another's (``bench run --pretrain-on``).
RETARGETS = {("coco17", "unity18"): _coco17_to_unity18}


def retarget(points: np.ndarray, source: Skeleton, target: Skeleton) -> np.ndarray:
    """3D joints ``(T, J_source, 3)`` of layout ``source`` as layout ``target`` ``(T, J_target, 3)``."""
    if source.name == target.name:
        return points
    fn = RETARGETS.get((source.name, target.name))
    if fn is None:
        raise ConfigError(f"no retargeting from layout {source.name!r} to {target.name!r} (have: "
                          f"{', '.join(f'{a} -> {b}' for a, b in RETARGETS)})")
    if points.ndim != 3 or points.shape[1:] != (source.num_joints, 3):
        raise ConfigError(f"expected joints of shape (T, {source.num_joints}, 3) in layout {source.name!r}, "
                          f"got {points.shape}")
    return fn(np.asarray(points, dtype=float))
