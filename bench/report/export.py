"""Exports of a stored run: its predictions beside the ground truth, in formats other tools open."""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import Sequence

from bench.core.errors import StoreError
from bench.core.types import Episode
from bench.io.mcap_io import write_episodes_mcap
from bench.run.store import read_record

__all__ = ["export_run_mcap"]


def export_run_mcap(store, record_path: str | PathLike[str], out_path: str | PathLike[str], *,
                    episodes: Sequence[Episode]) -> Path:
    """Write a stored run's predictions beside the ground truth of ``episodes`` to ``out_path``.

    ``store`` is a :class:`bench.run.store.Store`; ``record_path`` a record file (absolute, or relative to the
    store root). ``episodes`` are the episodes the run predicted, as the task prepared them (for fusion, one
    per sequence and delay, ids ``<seq>@100ms``); the CLI (``bench export mcap RUN``) builds them from the
    record's dataset, split and task. Every stored prediction must have its episode.
    """
    rp = Path(record_path)
    if not rp.is_absolute() and not rp.is_file():
        rp = Path(store.root) / rp
    try:
        record = read_record(rp)
    except OSError as exc:
        raise StoreError(f"{rp}: cannot read the run record ({exc.strerror})") from None
    preds = store.load_predictions(record)
    by_id = {e.id: e for e in episodes}
    missing = [p.episode_id for p in preds if p.episode_id not in by_id]
    if missing:
        raise StoreError(f"{rp}: {len(missing)} stored predictions have no episode among the {len(by_id)} given "
                         f"(first: {missing[:3]}); pass the episodes the run predicted")
    return write_episodes_mcap(out_path, [by_id[p.episode_id] for p in preds], preds,
                               method=f"{record.key.method}@{record.key.method_version}",
                               run={"key": record.key.as_dict()})
