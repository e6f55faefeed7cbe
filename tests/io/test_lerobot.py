"""LeRobot export through the real library. Skips (with the install hint) where lerobot does not import."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.core.errors import ConfigError
from bench.geometry.skeletons import COCO17, UNITY18
from bench.core.types import Episode, Prediction


@pytest.fixture(scope="module")
def lerobot():
    from bench.io.lerobot_io import require_lerobot

    try:
        return require_lerobot()
    except ConfigError as exc:
        pytest.skip(f"lerobot is not importable here: {exc}")


def _episodes(rng):
    return [Episode(id=f"seq{i}", dataset="dlsam", subject=f"s{i}", fps=30.0, skeleton=UNITY18,
                    labels={"category": cat}, joints3d=rng.normal(0, 0.3, (t, 18, 3)))
            for i, (t, cat) in enumerate([(6, "daily"), (4, "dance")])]


# Runs in a fresh process so that HF_HUB_OFFLINE=1 is set before huggingface_hub reads it, as a user would.
_REOPEN = """
import json, sys, torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
ds = LeRobotDataset(sys.argv[1], root=sys.argv[2])
loader = torch.utils.data.DataLoader(ds, batch_size=4, shuffle=False, num_workers=0)
out = {"state": [], "action": [], "episode_index": [], "task": [], "fps": ds.fps, "n": len(ds),
       "episodes": ds.num_episodes}
for batch in loader:
    out["state"] += batch["observation.state"].tolist()
    out["action"] += batch["action"].tolist()
    out["episode_index"] += batch["episode_index"].tolist()
    out["task"] += list(batch["task"])
print(json.dumps(out))
"""


def _reopen(repo_id: str, root: Path, tmp_path: Path) -> dict:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1", "HF_HOME": str(tmp_path / "hf")}
    proc = subprocess.run([sys.executable, "-c", _REOPEN, repo_id, str(root)], capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_export_then_reopen_offline_with_a_dataloader(lerobot, tmp_path):
    from bench.io.lerobot_io import export_lerobot

    eps = _episodes(np.random.default_rng(0))
    root = export_lerobot(eps, tmp_path / "ds", "hri-bench/test", fps=30)
    got = _reopen("hri-bench/test", root, tmp_path)
    assert got["fps"] == 30 and got["n"] == 10 and got["episodes"] == 2
    state = np.concatenate([e.joints3d.reshape(e.num_frames, -1) for e in eps]).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(got["state"], dtype=np.float32), state)
    # action = next-frame targets within each episode, the last frame repeated
    nxt = np.concatenate([np.concatenate([s[1:], s[-1:]]) for s in (state[:6], state[6:])])
    np.testing.assert_array_equal(np.asarray(got["action"], dtype=np.float32), nxt)
    assert got["episode_index"] == [0] * 6 + [1] * 4
    assert got["task"] == ["daily"] * 6 + ["dance"] * 4
    index = json.loads((root / "meta" / "hri_bench_episodes.json").read_text())
    assert [r["id"] for r in index] == ["seq0", "seq1"] and index[1]["subject"] == "s1"


def test_predictions_become_the_action(lerobot, tmp_path):
    from bench.io.lerobot_io import export_lerobot

    rng = np.random.default_rng(1)
    eps = _episodes(rng)
    preds = [Prediction(episode_id=e.id, joints3d=e.joints3d + 0.1) for e in eps]
    root = export_lerobot(eps, tmp_path / "ds", "hri-bench/pred", fps=30, predictions=preds[::-1],
                          task_label="category")
    got = _reopen("hri-bench/pred", root, tmp_path)
    want = np.concatenate([p.joints3d.reshape(p.joints3d.shape[0], -1) for p in preds]).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(got["action"], dtype=np.float32), want)


def test_export_errors(lerobot, tmp_path):
    from bench.io.lerobot_io import export_lerobot

    eps = _episodes(np.random.default_rng(2))
    (tmp_path / "exists").mkdir()
    with pytest.raises(ConfigError, match="expected a path that does not exist"):
        export_lerobot(eps, tmp_path / "exists", "a/b", fps=30)
    with pytest.raises(ConfigError, match="is at 30.0 fps, the dataset at 60; resample it first"):
        export_lerobot(eps, tmp_path / "x", "a/b", fps=60)
    with pytest.raises(ConfigError, match="no prediction for episode 'seq1'"):
        export_lerobot(eps, tmp_path / "x", "a/b", fps=30, predictions=[Prediction("seq0", joints3d=eps[0].joints3d)])
    coco = Episode(id="c", dataset="aistpp", subject="", fps=30.0, skeleton=COCO17, joints3d=np.zeros((3, 17, 3)))
    with pytest.raises(ConfigError, match="export one layout per dataset"):
        export_lerobot([eps[0], coco], tmp_path / "x", "a/b", fps=30)
    assert not (tmp_path / "x").exists()
