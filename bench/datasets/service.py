"""The service-robot interaction set of paper 003 (Bellarbi et al.): OpenNI/NITE skeletons of six interactive
activities by four persons, plus "No Activity". The set was never published; this is the project's format for it.

Paper 003 records it with the OpenNI tracker at 30 fps, 3D position and orientation per joint, which is exactly what
a CAD-60 skeleton file holds (NITE's per-joint orientation matrix + confidence, position + confidence). So the
on-disk format is CAD-60's (read by :mod:`bench.datasets.cad60`), with this set's own activity labels.

On disk (``<root>``)::

    data1/ .. data4/                 Person1 .. Person4
        activityLabel.txt            "<10-digit id>,<activity>," per line, then a line "END"
        <id>.txt                     one line per frame: 171 comma-separated numbers and a trailing comma;
                                     the last line is "END" (the CAD-60 skeleton file, see bench.datasets.cad60)

Activities (7): Hello, Stop, Call, Pointing (static: the user stays in view), Going, Coming (dynamic: the user
may leave the view, where NITE holds the last position and sets pos_conf 0), No Activity. Any other name in a
label file is a DatasetError naming the file and line.

Units at load: millimetres → metres; NITE axes kept (x right, y up, z away from the sensor, in metres).
CAD60 joint order (bench.geometry.skeletons.CAD60). 30 fps (paper 003: "skeleton tracking at 30 fps").
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Mapping, Sequence

from bench.datasets import cad60
from bench.datasets.base import SplitProtocol
from bench.core.errors import DatasetError
from bench.core.types import Episode

__all__ = ["ServiceRobot", "ACTIVITIES", "INTERACTIONS", "NO_ACTIVITY", "KIND", "read_activity_labels", "write"]

# Paper 003, section 2.1, in its order: four static, two dynamic, then the seventh class.
STATIC = ("Hello", "Stop", "Call", "Pointing")
DYNAMIC = ("Going", "Coming")
NO_ACTIVITY = "No Activity"
INTERACTIONS = STATIC + DYNAMIC
ACTIVITIES = INTERACTIONS + (NO_ACTIVITY,)
KIND: dict[str, str] = {**{a: "static" for a in STATIC}, **{a: "dynamic" for a in DYNAMIC}, NO_ACTIVITY: "none"}

def read_activity_labels(path: Path) -> list[tuple[str, str]]:
    """``activityLabel.txt`` → ``[(id, activity), ...]``: CAD-60's strict reader with :data:`ACTIVITIES`."""
    return cad60.read_activity_labels(path, strict=True, vocabulary=ACTIVITIES)


class ServiceRobot(cad60.CAD60Dataset):
    """Paper 003's service-robot activities: 15-joint NITE skeletons at 30 fps, 4 persons, 7 classes (unpublished).

    ``classes="activities"`` keeps the six interactions and drops No Activity (the CAD-60 option, reused).
    """

    name = "service"
    tasks = ("action", "joint-angles")
    description = "paper 003's service-robot set: Hello/Stop/Call/Pointing/Going/Coming + No Activity (CAD-60 format)"

    vocabulary = ACTIVITIES
    activities = INTERACTIONS

    def _labels(self, activity: str) -> dict[str, str]:
        return {"action": activity, "kind": KIND[activity]}

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        # CAD-60's protocols (same names, same seeds); only what they mean for this set is said differently.
        own = {"loso": "leave-one-person-out: one fold per data1..data4 (4 folds)",
               "random-75-25": "paper 003's own protocol: seeded 75/25 split of sequences, stratified by activity "
                               "(per sequence, never per 30-frame window)"}
        return {name: replace(p, description=own[name]) for name, p in super().split_protocols().items()}


def write(episodes: Sequence[Episode], root: Path, **options: object) -> None:
    """Write CAD60-layout episodes labelled with :data:`ACTIVITIES` as ``data<k>/`` folders under ``root``
    (:func:`bench.datasets.cad60.write` with this set's vocabulary). ``root`` must not hold ``data*`` folders
    yet. No options are accepted."""
    if options:
        raise DatasetError(f"service.write takes no options, got {sorted(options)}")
    root = Path(root)
    if root.is_dir() and any(root.glob("data*")):
        raise DatasetError("service.write needs a new or empty folder (it found data* entries)", path=root)
    cad60.write(episodes, root, vocabulary=ACTIVITIES)
