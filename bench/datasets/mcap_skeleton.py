"""A folder of MCAP recordings of skeleton topics, read as a dataset (adapter name ``mcap``).

On disk (``<root>``)::

    <name>.mcap ...     ROS 2 (CDR) recordings; skeleton topics /<episode>/ground_truth/joints3d|joints2d,
                        /<episode>/stream/<name>/joints3d and /<episode>/prediction/joints3d|joints2d of
                        type hri_bench_msgs/msg/Skeleton (see bench.io.mcap_io for the message and topics)

Every episode of every recording is one :class:`Episode`, with ``dataset="mcap"`` and the recorded dataset in
``meta["source_dataset"]``. Units are as recorded (metres, pixels, seconds from the recording's start); the
skeleton is the recorded layout when its joint names match a known one, else a layout built from the names.
Predictions recorded beside the ground truth are available from :meth:`MCAPSkeleton.predictions`, so a
run exported with ``export_run_mcap`` can be re-scored from the recording alone. Other topics are ignored.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Sequence

from bench.datasets.base import Dataset
from bench.core.errors import DatasetError
from bench.io.mcap_io import read_mcap, write_episodes_mcap
from bench.core.types import Episode, Prediction

__all__ = ["MCAPSkeleton", "write"]


class MCAPSkeleton(Dataset):
    """Skeleton recordings in MCAP (ROS 2 messages), e.g. exported runs or robot logs."""

    name = "mcap"
    description = "a folder of MCAP recordings of hri_bench_msgs/Skeleton topics (ground truth, streams, predictions)"

    def _recordings(self) -> list[Path]:
        files = sorted(p for p in self.root.rglob("*.mcap") if p.is_file())
        if not files:
            raise DatasetError("expected at least one .mcap recording, found none", path=self.root)
        return files

    def _load(self) -> list[Episode]:
        episodes: list[Episode] = []
        self._predictions: dict[str, list[Prediction]] = {}
        seen: dict[str, Path] = {}
        for path in self._recordings():
            rec = read_mcap(self._read(path))
            for ep in rec.episodes:
                if ep.id in seen:
                    raise DatasetError(f"episode {ep.id!r} is also in {seen[ep.id].relative_to(self.root)}; "
                                       "expected unique episode ids across recordings", path=path)
                seen[ep.id] = path
                episodes.append(replace(ep, dataset=self.name, meta={
                    **ep.meta, "source_dataset": ep.dataset, "recording": str(path.relative_to(self.root))}))
            if rec.predictions:
                self._predictions.setdefault(rec.method or "", []).extend(rec.predictions)
        return episodes

    def predictions(self, method: str | None = None) -> list[Prediction]:
        """Predictions recorded beside the episodes: of ``method`` (as recorded, e.g. ``"ekf@1"``), or all."""
        self.episodes()
        if method is None:
            return [p for preds in self._predictions.values() for p in preds]
        if method not in self._predictions:
            raise DatasetError(f"no predictions of method {method!r} in the recordings; found "
                               f"{sorted(self._predictions) or 'none'}", path=self.root)
        return list(self._predictions[method])


def write(episodes: Sequence[Episode], root: Path, *, name: str = "episodes",
          predictions: Sequence[Prediction] | None = None, method: str | None = None) -> None:
    """Write ``episodes`` (and optional predictions) as ``root/<name>.mcap``, which :class:`MCAPSkeleton` reads."""
    write_episodes_mcap(Path(root) / f"{name}.mcap", episodes, predictions, method=method)
