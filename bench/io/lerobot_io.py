"""Export episodes (and a method's predictions) as a LeRobot dataset, through the real ``lerobot`` library.

Paste::

    from bench.io.lerobot_io import export_lerobot
    export_lerobot(episodes, Path("out/aistpp_lerobot"), "hri-bench/aistpp", fps=60)
    # re-open offline: HF_HUB_OFFLINE=1, LeRobotDataset("hri-bench/aistpp", root="out/aistpp_lerobot")

Per frame ``t`` of each episode (one LeRobot episode per bench episode, in order)::

    observation.state   float32 (J*3,)   joints3d[t] flattened (x, y, z metres per joint), or, for a 2D-only
                                         episode, the first person's joints2d[t] (x, y pixels, visibility)
    action              float32 (J*3,)   the method's output for frame t when ``predictions`` are given,
                                         else the next frame's joints (state[t + 1]; the last frame repeats)
    task                str              the episode's label (see ``task_label``)

NaN (missing joints) are kept as NaN. Feature names are ``<joint>.<axis>``. Beside LeRobot's own files the
export writes ``meta/hri_bench_episodes.json``: for each LeRobot episode index the bench episode id, dataset,
subject, labels and skeleton, so the rows can be joined back.

``lerobot`` is an optional dependency with a particular install route on Python 3.11 (lerobot 0.4.4 with
``--no-deps``; its dataset module imports torchvision at import time); see the README's LeRobot section.
"""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path
from typing import Sequence

import numpy as np

from bench.core.errors import ConfigError
from bench.core.types import Episode, Prediction

__all__ = ["export_lerobot", "episode_state", "require_lerobot", "TASK_LABELS"]

# Labels tried, in order, for a frame's "task" when task_label is not given.
TASK_LABELS = ("action", "class", "gesture", "move", "genre", "category")
_INSTALL = ("pip install --no-deps lerobot==0.4.4 && pip install 'datasets>=4,<5' 'huggingface-hub>=0.34.2,<0.36' "
            "'av>=15,<16' 'accelerate>=1.10,<2' 'packaging<26' pyarrow pillow, with torch 2.14.1 + "
            "torchvision 0.29.1 (see README, LeRobot export)")


def require_lerobot():
    """The ``LeRobotDataset`` class, or a ConfigError saying how to install it."""
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except (ImportError, RuntimeError, OSError) as exc:
        # RuntimeError: a torchvision built for another torch ("operator torchvision::nms does not exist")
        raise ConfigError(f"LeRobot export needs lerobot and a torchvision that matches torch "
                          f"({type(exc).__name__}: {exc}); install: {_INSTALL}") from None
    return LeRobotDataset


def episode_state(ep: Episode) -> tuple[np.ndarray, tuple[str, ...]]:
    """``(T, J*3)`` float32 observation rows of ``ep`` and their feature names."""
    names = ep.skeleton.joints
    if ep.joints3d is not None:
        return ep.joints3d.reshape(ep.joints3d.shape[0], -1).astype(np.float32), tuple(
            f"{j}.{a}" for j in names for a in "xyz")
    if ep.joints2d is not None:
        return ep.joints2d[:, 0].reshape(ep.joints2d.shape[0], -1).astype(np.float32), tuple(
            f"{j}.{a}" for j in names for a in ("u", "v", "visibility"))
    raise ConfigError(f"episode {ep.id!r} has no joints3d or joints2d to export")


def _action(ep: Episode, state: np.ndarray, pred: Prediction | None) -> np.ndarray:
    if pred is None:
        return np.concatenate([state[1:], state[-1:]], axis=0)                 # (T, D) next-frame targets
    arr = pred.joints3d if ep.joints3d is not None else (None if pred.joints2d is None else pred.joints2d[:, 0])
    if arr is None:
        raise ConfigError(f"prediction for {ep.id!r} has no {'joints3d' if ep.joints3d is not None else 'joints2d'}")
    out = np.asarray(arr, dtype=np.float32).reshape(arr.shape[0], -1)
    if out.shape != state.shape:
        raise ConfigError(f"prediction for {ep.id!r}: expected {state.shape[0]} frames of {state.shape[1]} values, "
                          f"got shape {tuple(arr.shape)}")
    return out


def _task(ep: Episode, task_label: str | None) -> str:
    if task_label is not None:
        if task_label not in ep.labels:
            raise ConfigError(f"episode {ep.id!r} has no label {task_label!r} (labels: {sorted(ep.labels)})")
        return str(ep.labels[task_label])
    return next((str(ep.labels[k]) for k in TASK_LABELS if ep.labels.get(k)), ep.dataset or "motion")


def export_lerobot(episodes: Sequence[Episode], root: str | PathLike[str], repo_id: str, *, fps: int,
                   predictions: Sequence[Prediction] | None = None, task_label: str | None = None,
                   robot_type: str = "human") -> Path:
    """Write ``episodes`` to a new LeRobot dataset at ``root`` (which must not exist) and return ``root``.

    Every episode must be at ``fps`` (resample first, e.g. with ``bench.datasets.base.resample_episode``) and
    share one state size. ``predictions`` (matched by episode id) become the ``action``; every episode then
    needs one. ``task_label`` picks the label used as the task (default: the first of ``TASK_LABELS``).
    """
    LeRobotDataset = require_lerobot()
    root = Path(root)
    if root.exists():
        raise ConfigError(f"{root}: LeRobot creates the dataset folder itself; expected a path that does not exist")
    if not episodes:
        raise ConfigError("no episodes to export")
    preds = {p.episode_id: p for p in predictions} if predictions is not None else None
    rows = []
    for ep in episodes:
        if abs(ep.fps - fps) > 1e-6:
            raise ConfigError(f"episode {ep.id!r} is at {ep.fps} fps, the dataset at {fps}; resample it first")
        if preds is not None and ep.id not in preds:
            raise ConfigError(f"no prediction for episode {ep.id!r}")
        state, names = episode_state(ep)
        rows.append((ep, state, names, _action(ep, state, None if preds is None else preds[ep.id])))
    names = rows[0][2]
    for ep, state, n, _ in rows:
        if n != names:
            raise ConfigError(f"episode {ep.id!r} has state features {len(n)} ({ep.skeleton.name}), the first "
                              f"episode {len(names)} ({rows[0][0].skeleton.name}); export one layout per dataset")
    dim = (len(names),)
    features = {
        "observation.state": {"dtype": "float32", "shape": dim, "names": list(names)},
        "action": {"dtype": "float32", "shape": dim, "names": list(names)},
    }
    ds = LeRobotDataset.create(repo_id, fps=int(fps), features=features, root=root, robot_type=robot_type,
                               use_videos=False)
    index = []
    for i, (ep, state, _, action) in enumerate(rows):
        task = _task(ep, task_label)
        for t in range(state.shape[0]):
            ds.add_frame({"observation.state": state[t], "action": action[t], "task": task})
        ds.save_episode()
        index.append({"episode_index": i, "id": ep.id, "dataset": ep.dataset, "subject": ep.subject,
                      "labels": dict(ep.labels), "skeleton": ep.skeleton.name, "task": task,
                      "frames": int(state.shape[0]), "action": "prediction" if preds is not None else "next_state"})
    ds.finalize()  # without it the parquet footers are missing and re-opening tries the Hub
    (root / "meta" / "hri_bench_episodes.json").write_text(json.dumps(index, indent=2, sort_keys=True) + "\n")
    return root
