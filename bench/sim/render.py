"""Draw simulated people as shaded limb capsules on cluttered backgrounds, with exact 2D ground truth.

A pinhole :class:`bench.geometry.camera.Camera` (OpenCV convention: camera x right, y down, z forward; pixels with the origin at the
top-left pixel's centre) projects the sim joints. People are painted far to near (painter's algorithm over
limb capsules, a torso polygon and a head disc), so a body part hides what is behind it; a part-label buffer
drawn in the same order gives each joint's visibility:

- ``2`` visible: the joint projects inside the image and the part on top there is one of its own;
- ``1`` occluded: another part (own body or another person) or an occluding object is on top, or it is a face
  point on the far side of the head;
- ``0`` outside the image (or behind the camera).

The 2D positions are the exact projections of the 3D joints whatever the visibility. Motion blur averages
sub-frame renders over half a frame interval (the number of sub-frames grows with image speed).
Frames are RGB uint8. Needs OpenCV (``pip install 'hri-bench[vision]'``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from bench.geometry.camera import Camera, project
from bench.sim.body import SIM_JOINTS
from bench.core.errors import ConfigError

__all__ = ["RenderResult", "render_people", "background", "write_video", "write_images"]

_I = {n: i for i, n in enumerate(SIM_JOINTS)}


def _cv2():
    try:
        import cv2
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ConfigError("the renderer needs OpenCV: pip install 'hri-bench[vision]'") from exc
    return cv2


# Parts: (joint a, joint b, radius in fractions of stature, colour slot: 0 shirt, 1 trousers, 2 skin, 3 shoes)
_PARTS: tuple[tuple[str, str, float, int], ...] = (
    ("left_hip", "left_knee", 0.040, 1), ("left_knee", "left_ankle", 0.030, 1), ("left_heel", "left_toe", 0.020, 3),
    ("right_hip", "right_knee", 0.040, 1), ("right_knee", "right_ankle", 0.030, 1),
    ("right_heel", "right_toe", 0.020, 3),
    ("pelvis", "spine", 0.085, 1), ("spine", "chest", 0.085, 0), ("chest", "thorax", 0.090, 0),
    ("thorax", "upper_neck", 0.028, 2),
    ("left_shoulder", "left_elbow", 0.028, 0), ("left_elbow", "left_wrist", 0.022, 2),
    ("left_wrist", "left_hand", 0.020, 2),
    ("right_shoulder", "right_elbow", 0.028, 0), ("right_elbow", "right_wrist", 0.022, 2),
    ("right_wrist", "right_hand", 0.020, 2),
)
_HEAD_RADIUS = 0.062
_PA = np.array([_I[a] for a, _, _, _ in _PARTS])
_PB = np.array([_I[b] for _, b, _, _ in _PARTS])
_TORSO = np.array([_I[n] for n in ("left_shoulder", "right_shoulder", "right_hip", "left_hip")])
_HEAD_PART, _TORSO_PART = len(_PARTS), len(_PARTS) + 1
_NPARTS = len(_PARTS) + 2
_FACE = np.array([_I[n] for n in ("nose", "left_eye", "right_eye", "left_ear", "right_ear")])
# For each sim joint, the parts that may legitimately lie on top of it.
_OWN: list[set[int]] = [set() for _ in SIM_JOINTS]
for _k, (_a, _b, _, _) in enumerate(_PARTS):
    _OWN[_I[_a]].add(_k)
    _OWN[_I[_b]].add(_k)
for _n in ("head", "head_top", "nose", "left_eye", "right_eye", "left_ear", "right_ear", "upper_neck"):
    _OWN[_I[_n]].add(_HEAD_PART)
for _n in ("left_shoulder", "right_shoulder", "left_hip", "right_hip", "pelvis", "spine", "chest", "thorax"):
    _OWN[_I[_n]].update({_TORSO_PART, 6, 7, 8})
for _s in ("left", "right"):
    _OWN[_I[f"{_s}_ankle"]].add(next(k for k, p in enumerate(_PARTS) if p[0] == f"{_s}_heel"))
_OWN_MASK = np.zeros((len(SIM_JOINTS), _NPARTS), dtype=bool)
for _j, _s in enumerate(_OWN):
    _OWN_MASK[_j, list(_s)] = True
OCCLUDER_LABEL = np.iinfo(np.uint16).max


def background(rng: np.random.Generator, camera: Camera, clutter: int = 14) -> np.ndarray:
    """A seeded cluttered room (H, W, 3) uint8: textured wall and floor, furniture blocks, posters, lines."""
    cv2 = _cv2()
    w, h = camera.width, camera.height
    img = np.empty((h, w, 3), np.float32)
    wall, floor = rng.uniform(90, 220, 3), rng.uniform(50, 160, 3)
    horizon = project(camera, camera.position + np.array([camera.R[2, 0], 0.0, camera.R[2, 2]]) * 50.0
                      - np.array([0.0, camera.position[1], 0.0]))[1]
    hz = int(np.clip(np.nan_to_num(horizon, nan=h / 2), 0, h))
    img[:hz] = wall
    img[hz:] = floor
    noise = cv2.GaussianBlur(rng.normal(0, 18, (h, w)).astype(np.float32), (0, 0), 1.5)
    img += noise[..., None]
    for _ in range(clutter):
        c = tuple(float(v) for v in rng.uniform(20, 235, 3))
        x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
        kind = rng.integers(0, 4)
        if kind == 0:
            cv2.rectangle(img, (x0, y0), (x0 + int(rng.integers(8, w // 3)), y0 + int(rng.integers(8, h // 3))), c, -1)
        elif kind == 1:
            cv2.circle(img, (x0, y0), int(rng.integers(4, h // 6)), c, -1)
        elif kind == 2:
            cv2.line(img, (x0, y0), (int(rng.integers(0, w)), int(rng.integers(0, h))), c, int(rng.integers(1, 4)))
        else:
            pts = rng.integers(0, [w, h], size=(int(rng.integers(3, 6)), 2)).astype(np.int32)
            cv2.fillPoly(img, [pts], c)
    for k in range(1, 6):   # floor tile lines give perspective cues
        y = hz + (h - hz) * k / 6
        cv2.line(img, (0, int(y)), (w, int(y)), tuple(float(v) for v in floor * 0.8), 1)
    return np.clip(img, 0, 255).astype(np.uint8)


@dataclass(frozen=True, slots=True, eq=False)
class RenderResult:
    frames: np.ndarray         # (T, H, W, 3) uint8 RGB
    joints2d: np.ndarray       # (T, P, J_sim, 3) x, y pixels, visibility in {0, 1, 2}
    boxes: np.ndarray          # (T, P, 4) x, y, w, h pixels of each person's drawn extent; NaN when not in view
    occluder_mask: np.ndarray  # (H, W) bool, pixels covered by occluding objects


def _person_colours(rng: np.random.Generator) -> np.ndarray:
    skin = np.array([rng.uniform(150, 240), rng.uniform(110, 190), rng.uniform(80, 160)])
    return np.stack([rng.uniform(20, 235, 3), rng.uniform(20, 200, 3), skin, rng.uniform(10, 90, 3)])


def _draw(cv2, img, labels, uv, z, radius_px, colours, person_ids):
    """Paint all people of one instant far to near; ``labels`` (if not None) gets part ids + 1."""
    items = []   # (depth, person, part)
    for p in range(len(uv)):
        za, zb = z[p][_PA], z[p][_PB]
        for k in range(len(_PARTS)):
            items.append(((za[k] + zb[k]) / 2, p, k))
        items.append((float(z[p][_I["head"]]), p, _HEAD_PART))
        items.append((float(z[p][_TORSO].mean()) + 0.02, p, _TORSO_PART))
    items.sort(key=lambda it: -it[0])
    for depth, p, k in items:
        if not np.isfinite(depth) or depth <= 0.05:
            continue
        col = colours[p]
        shade = float(np.clip(1.15 - 0.05 * depth, 0.6, 1.1))
        lab = person_ids[p] * _NPARTS + k + 1
        if k == _HEAD_PART:
            c = tuple(int(v) for v in np.round(uv[p][_I["head"]] * 4))
            r = max(1, int(round(radius_px[p][_I["head"]] * _HEAD_RADIUS * 4)))
            base = col[2] * shade
            cv2.circle(img, c, r, tuple(float(v) for v in base * 0.75), -1, cv2.LINE_AA, 2)
            cv2.circle(img, (c[0] - r // 4, c[1] - r // 4), max(1, r * 2 // 3), tuple(float(v) for v in base), -1,
                       cv2.LINE_AA, 2)
            if labels is not None:
                cv2.circle(labels, c, r, lab, -1, cv2.LINE_8, 2)
            continue
        if k == _TORSO_PART:
            pts = np.round(uv[p][_TORSO] * 4).astype(np.int32)
            cv2.fillConvexPoly(img, pts, tuple(float(v) for v in col[0] * shade * 0.85), cv2.LINE_AA, 2)
            if labels is not None:
                cv2.fillConvexPoly(labels, pts, lab, cv2.LINE_8, 2)
            continue
        a, b = uv[p][_PA[k]], uv[p][_PB[k]]
        r_px = radius_px[p][_PA[k]] * _PARTS[k][2]
        pa = tuple(int(v) for v in np.round(a * 4))
        pb = tuple(int(v) for v in np.round(b * 4))
        base = col[_PARTS[k][3]] * shade
        th = max(1, int(round(2 * r_px)))
        cv2.line(img, pa, pb, tuple(float(v) for v in base * 0.7), th, cv2.LINE_AA, 2)
        off = max(1, int(round(r_px * 4 / 3)))     # a lighter core, up-left of the axis: a lit cylinder
        cv2.line(img, (pa[0] - off, pa[1] - off), (pb[0] - off, pb[1] - off), tuple(float(v) for v in base),
                 max(1, th // 2), cv2.LINE_AA, 2)
        if labels is not None:
            cv2.line(labels, pa, pb, lab, th, cv2.LINE_8, 2)


def render_people(people: Sequence[np.ndarray], statures: Sequence[float], camera: Camera, *, fps: float,
                  rng: np.random.Generator, blur: bool = True, occlusion: int = 1,
                  bg: np.ndarray | None = None) -> RenderResult:
    """Render ``people`` (each ``(T, J_sim, 3)`` world metres, the first is the subject) through ``camera``.

    ``occlusion`` occluding objects (boxes, poles, discs) are placed over the subject's image region and drawn
    in front of everyone. Deterministic given ``rng``.
    """
    cv2 = _cv2()
    if not people:
        raise ConfigError("render_people needs at least one person")
    T = people[0].shape[0]
    if any(p.shape != (T, len(SIM_JOINTS), 3) for p in people):
        raise ConfigError(f"expected every person as (T={T}, {len(SIM_JOINTS)}, 3) sim joints, got "
                          f"{[p.shape for p in people]}")
    W, H = camera.width, camera.height
    P = len(people)
    pos = np.stack(people, axis=1)                                            # (T, P, J, 3)
    proj = project(camera, pos)                                               # (T, P, J, 3)
    st = np.asarray(statures, float)[None, :, None]
    rad = camera.fx * st / np.where(proj[..., 2] > 0.05, proj[..., 2], np.inf)  # px per unit of stature fraction
    colours = [_person_colours(rng) for _ in range(P)]
    bg = background(rng, camera) if bg is None else bg
    # Occluders over the subject's region (its box over the take), drawn last.
    occ = np.zeros((H, W), np.uint8)
    occ_img = np.zeros((H, W, 3), np.uint8)
    uv0 = proj[:, 0, :, :2]
    ok = np.isfinite(uv0).all(-1)
    if occlusion > 0 and ok.any():
        lo, hi = np.percentile(uv0[ok], 5, axis=0), np.percentile(uv0[ok], 95, axis=0)
        bw, bh = max(hi[0] - lo[0], 10.0), max(hi[1] - lo[1], 10.0)
        for _ in range(occlusion):
            c = tuple(float(v) for v in rng.uniform(30, 220, 3))
            cx, cy = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1] + 0.2 * bh, hi[1])
            kind = rng.integers(0, 3)
            if kind == 0:     # a box or table edge
                sw, sh = rng.uniform(0.4, 0.9) * bw, rng.uniform(0.15, 0.35) * bh
                pts = ((int(cx - sw / 2), int(cy - sh / 2)), (int(cx + sw / 2), int(cy + sh / 2)))
                cv2.rectangle(occ_img, *pts, c, -1)
                cv2.rectangle(occ, *pts, 1, -1)
            elif kind == 1:   # a pole or door frame
                sw = rng.uniform(0.08, 0.2) * bw
                pts = ((int(cx - sw / 2), 0), (int(cx + sw / 2), H))
                cv2.rectangle(occ_img, *pts, c, -1)
                cv2.rectangle(occ, *pts, 1, -1)
            else:             # a plant or ball
                r = int(rng.uniform(0.1, 0.25) * bh)
                cv2.circle(occ_img, (int(cx), int(cy)), r, c, -1)
                cv2.circle(occ, (int(cx), int(cy)), r, 1, -1)
    occ_mask = occ.astype(bool)
    frames = np.empty((T, H, W, 3), np.uint8)
    vis = np.zeros((T, P, len(SIM_JOINTS)), np.int8)
    labels = np.zeros((H, W), np.uint16)
    ids = list(range(P))
    for t in range(T):
        # sub-frames over the half interval before t, more of them the faster the image moves
        if blur and t > 0:
            disp = np.nanmax(np.linalg.norm(proj[t, ..., :2] - proj[t - 1, ..., :2], axis=-1), initial=0.0)
            n_sub = int(np.clip(np.ceil(np.nan_to_num(disp) / 6.0), 1, 5))
        else:
            n_sub = 1
        acc = None
        for s in np.linspace(0.5, 0.0, n_sub) if n_sub > 1 else (0.0,):
            if s > 0:
                q = pos[t] - s * (pos[t] - pos[t - 1])
                pq = project(camera, q)
                rq = camera.fx * st[0] / np.where(pq[..., 2] > 0.05, pq[..., 2], np.inf)
            else:
                pq, rq = proj[t], rad[t]
            img = bg.copy()
            last = s == 0.0
            if last:
                labels[:] = 0
            _draw(cv2, img, labels if last else None, np.nan_to_num(pq[..., :2], nan=-1e4), pq[..., 2], rq, colours, ids)
            if occlusion > 0:
                img[occ_mask] = occ_img[occ_mask]
            acc = img.astype(np.float32) if acc is None else acc + img
        frames[t] = np.clip(np.round(acc / n_sub), 0, 255).astype(np.uint8) if n_sub > 1 else acc.astype(np.uint8)
        # visibility of every joint from the label buffer of the instant t itself
        uv = proj[t, ..., :2]
        inside = np.isfinite(uv).all(-1) & (uv[..., 0] >= -0.5) & (uv[..., 0] < W - 0.5) & \
            (uv[..., 1] >= -0.5) & (uv[..., 1] < H - 0.5)
        px = np.clip(np.round(np.nan_to_num(uv)).astype(int), 0, [W - 1, H - 1])
        lab = labels[px[..., 1], px[..., 0]].astype(np.int64)                  # (P, J)
        owner, part = (lab - 1) // _NPARTS, (lab - 1) % _NPARTS
        mine = (lab == 0) | ((owner == np.arange(P)[:, None]) & _OWN_MASK[np.arange(len(SIM_JOINTS))[None, :], part])
        behind_head = proj[t][:, _FACE, 2] > proj[t][:, [_I["head"]], 2] + 0.01
        mine[:, _FACE] &= ~behind_head
        v = np.where(mine, 2, 1)
        if occlusion > 0:
            v = np.where(occ_mask[px[..., 1], px[..., 0]], 1, v)
        vis[t] = np.where(inside, v, 0)
    # boxes: joint extent padded by the limb radius, clipped to the image
    pad = rad * 0.06
    lo = np.nanmin(proj[..., :2] - pad[..., None], axis=2)
    hi = np.nanmax(proj[..., :2] + pad[..., None], axis=2)
    lo = np.clip(lo, 0, [W, H])
    hi = np.clip(hi, 0, [W, H])
    boxes = np.concatenate([lo, hi - lo], axis=-1)
    empty = ~(boxes[..., 2:] > 0).all(-1) | ~(vis > 0).any(-1)
    boxes[empty] = np.nan
    j2d = np.concatenate([proj[..., :2], vis[..., None].astype(float)], axis=-1)
    return RenderResult(frames=frames, joints2d=j2d, boxes=boxes, occluder_mask=occ_mask)


def write_video(frames: np.ndarray, path: str | Path, fps: float) -> Path:
    """Write RGB ``frames (T, H, W, 3)`` uint8 to an mp4 (OpenCV ``mp4v``)."""
    cv2 = _cv2()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    H, W = frames.shape[1:3]
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (W, H))
    if not vw.isOpened():
        raise ConfigError(f"OpenCV cannot open an mp4v video writer for {path}")
    try:
        for f in frames:
            vw.write(np.ascontiguousarray(f[..., ::-1]))
    finally:
        vw.release()
    return path


def write_images(frames: np.ndarray, folder: str | Path, pattern: str = "RGB_{}.png", start: int = 1) -> list[Path]:
    """Write RGB frames as images named ``pattern.format(start + k)`` (CAD-60 style ``RGB_1.png`` by default)."""
    cv2 = _cv2()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for k, f in enumerate(frames):
        p = folder / pattern.format(start + k)
        if not cv2.imwrite(str(p), np.ascontiguousarray(f[..., ::-1])):
            raise ConfigError(f"OpenCV could not write {p}")
        out.append(p)
    return out
