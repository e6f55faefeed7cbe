"""The task protocol: what every task implements, and the hooks the run and report layers call on every task.

A task turns loaded episodes into the episodes a method sees (:meth:`TaskBase.prepare`) and scores the
method's predictions against them (:meth:`TaskBase.score`); its protocol and inputs hashes are part of every
cell key. The other hooks have defaults, so the runner and the leaderboard call them on any task without
asking whether it has them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Mapping, Sequence

import numpy as np

from bench.core.errors import ConfigError
from bench.core.types import Episode, MetricValue, Prediction, Skeleton, Task

__all__ = ["TaskBase", "ReportFigure", "ComplexitySection", "RESAMPLE_SEED", "scored_frames"]

# The seed of every bootstrap a task's score draws, whatever the cell's training seed: records over the same units
# then share their resamples, so their CIs are comparable and their difference has a paired bootstrap
# (bench.report.ranking). A cell's own seed still seeds its training and any simulated inputs.
RESAMPLE_SEED = 0


def scored_frames(ep: Episode) -> np.ndarray:
    """The indices of the frames ``Episode.labelled`` marks, every frame where it is missing (or mis-shaped)."""
    t_n = ep.num_frames
    lab = ep.labelled
    if lab is not None and np.asarray(lab).shape == (t_n,):
        return np.flatnonzero(np.asarray(lab, dtype=bool))
    return np.arange(t_n)


@dataclass(frozen=True, slots=True)
class ReportFigure:
    """A figure an analysis writes beside the leaderboard, shown under the task's tables when it exists."""

    path: str          # relative to the leaderboard folder
    alt: str
    caption: str       # what it shows and where its provenance is


@dataclass(frozen=True, slots=True)
class ComplexitySection:
    """A model-complexity table for the task: each method's network at the paper's input, from the records'
    ``complexity["params_paper_config@HxW"]``, beside the paper's claims, as ratios to ``reference``."""

    reference: str                                   # registry name of the method the ratios divide by
    paper_names: Mapping[str, str] = field(default_factory=dict)   # registry name -> the paper's name


class TaskBase:
    """Base class of the tasks."""

    spec: ClassVar[Task]
    # how a deadline curve is drawn (bench.tasks.streaming): "stored" (per-frame methods: from the stored
    # predictions), "rerun" (stateful methods: re-run on the frames they would have started on), None (not yet)
    streaming: ClassVar[str | None] = None
    # whether a prefix of an episode is still an input of the task (early recognition, bench.report.early)
    early: ClassVar[bool] = False
    figures: ClassVar[tuple[ReportFigure, ...]] = ()
    complexity: ClassVar[ComplexitySection | None] = None

    def prepare(self, episodes: Sequence[Episode], seed: int) -> list[Episode]:
        raise NotImplementedError

    def score(self, episodes: Sequence[Episode], predictions: Sequence[Prediction], seed: int) -> list[MetricValue]:
        raise NotImplementedError

    def protocol_hash(self) -> str:
        raise NotImplementedError

    def inputs_hash(self) -> str:
        raise NotImplementedError

    def extras(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> dict[str, object]:
        """Task-specific tables stored in the record (confusion matrix, curves, ...); none by default."""
        return {}

    def values(self, episodes: Sequence[Episode], predictions: Sequence[Prediction]) -> dict[str, float]:
        """The metric values alone (no CIs): what a deadline curve plots at each latency. By default the
        values of :meth:`score`; tasks with a cheaper path (no bootstrap) override it."""
        return {m.name: m.value for m in self.score(episodes, predictions, RESAMPLE_SEED)}

    def stream(self, episode: Episode, prediction: Prediction, used: np.ndarray) -> Prediction:
        """``prediction`` as a streaming method would have it (:mod:`bench.tasks.streaming`): at each frame ``i``
        the output of frame ``used[i]`` (none where -1). ``prediction`` has a row per frame: the stored one of a
        per-frame method, or a re-run's spread over the video (rows it never computed empty). Tasks whose
        ``streaming`` is None are not streamed yet."""
        raise ConfigError(f"streaming evaluation of the {self.spec.name} task is not implemented yet (keypoints2d "
                          "and fusion are streamed from stored predictions, tracking by re-running its methods)")

    def startable(self, episode: Episode) -> np.ndarray | None:
        """The frames of ``episode`` a streaming method can start on (a ``(T,)`` mask), None for every frame."""
        return None

    def streamed(self, episode: Episode) -> bool:
        """Whether a deadline curve streams ``episode``: the clean ones by default (a robustness copy, e.g. a
        blurred video, is not a stream of its own)."""
        return not episode.condition

    def adapt_layout(self, episodes: Sequence[Episode], target: Skeleton) -> list[Episode]:
        """``episodes`` in the joint layout ``target`` (pre-training on another dataset); kept as they are by
        default, for tasks that do not retarget."""
        return list(episodes)
