"""Exports of a stored run: its predictions beside the ground truth, in formats other tools open."""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path
from typing import Sequence

from bench.core.errors import ConfigError, StoreError
from bench.core.files import atomic_write_bytes
from bench.core.types import Episode, RunRecord
from bench.io.mcap_io import write_episodes_mcap
from bench.run.store import Store

__all__ = ["export_run_mcap", "export_coco_results"]


def export_run_mcap(store: Store, record: RunRecord, out_path: str | PathLike[str], *,
                    episodes: Sequence[Episode]) -> Path:
    """Write a stored run's predictions beside the ground truth of ``episodes`` to ``out_path`` (atomically).

    ``record`` is a run record of ``store``. ``episodes`` are the episodes the run predicted, as the task prepared
    them (for fusion, one per sequence and delay, ids ``<seq>@100ms``); the CLI (``bench export mcap --run``)
    builds them from the record's dataset, split and task. Every stored prediction must have its episode.
    """
    preds = store.load_predictions(record)
    by_id = {e.id: e for e in episodes}
    missing = [p.episode_id for p in preds if p.episode_id not in by_id]
    if missing:
        raise StoreError(f"{record.predictions['path']}: {len(missing)} stored predictions have no episode among "
                         f"the {len(by_id)} given (first: {missing[:3]}); pass the episodes the run predicted")
    return write_episodes_mcap(out_path, [by_id[p.episode_id] for p in preds], preds,
                               method=f"{record.key.method}@{record.key.method_version}",
                               run={"key": record.key.as_dict()})


def export_coco_results(store: Store, record: RunRecord, out_path: str | PathLike[str], *, episodes: Sequence[Episode]) -> Path:
    """Write a stored keypoints2d run on a COCO-format set as the standard COCO keypoint results JSON (what
    ``bench score coco-keypoints GT.json RESULTS.json`` and pycocotools' ``loadRes`` read); returns its path."""
    from bench.tasks.keypoints2d import coco_results

    if record.key.task != "keypoints2d":
        raise ConfigError(f"COCO results are keypoint detections; this run is the {record.key.task} task on "
                          f"{record.key.dataset}")
    results = coco_results(episodes, store.load_predictions(record))
    out = Path(out_path)
    atomic_write_bytes(out, (json.dumps(results) + "\n").encode())
    return out
