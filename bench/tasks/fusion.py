"""The fusion task (paper 001): full-body 3D now from a real-time upper-body stream and a delayed full-body one."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Sequence

import numpy as np

from bench.datasets.base import resample_episode
from bench.sensors.streams import SmartphoneFullBody, VRUpperBody
from bench.core.errors import ConfigError, MethodError, MetricError
from bench.core.hashing import stable_hash
from bench.metrics.bootstrap import bootstrap_mean_ci, bootstrap_mean_units
from bench.metrics.pose3d import per_joint_errors
from bench.geometry.skeletons import retarget, root_relative
from bench.tasks import TASKS
from bench.tasks.base import ReportFigure, TaskBase
from bench.core.types import Episode, MetricValue, Prediction, Skeleton

__all__ = ["FusionProtocol", "FusionTask"]


@dataclass(frozen=True, slots=True)
class FusionProtocol:
    """Paper 001's protocol: 30 fps, 30 past frames before scoring starts, delays of 100 and 400 ms."""

    fps: float = 30.0                                   # every sequence is resampled to this rate
    delays: tuple[float, ...] = (0.1, 0.4)              # seconds of full-body stream delay
    past_frames: int = 30                               # frames of history before the first scored frame
    upper: VRUpperBody = field(default_factory=VRUpperBody)
    full: SmartphoneFullBody = field(default_factory=SmartphoneFullBody)
    bootstrap_resamples: int = 1000


def _ms(delay: float) -> str:
    return f"{int(round(delay * 1000))}ms"


class FusionTask(TaskBase):
    figures = (ReportFigure("analysis/fusion_sensors.png", "fusion sensor sweep",
                            "How the filters fare as the phone stream gets noisier (`bench sweep-sensors`, an analysis "
                            "computed outside the store, with its provenance in `analysis/fusion_sensors.json`):"),)
    """Simulates the two streams from ground truth (where the data has none) and scores MPJPE per delay."""

    spec = TASKS["fusion"]
    # a causal fusion method's output for frame j uses what had arrived by j (tests/test_fusion.py checks it);
    # sensor samples queue while it is busy, so at its next step it has consumed all of them: its output for j
    # is its offline output for j, and the streaming one follows from the stored predictions
    streaming = "stored"

    def streamed(self, episode: Episode) -> bool:
        return True                  # the delay conditions are the sensor streams themselves

    def stream(self, episode: Episode, prediction: Prediction, used: np.ndarray) -> Prediction:
        """At frame ``i`` the pose output for frame ``used[i]``, on top of the full-body stream's delay; a scored
        frame whose output is not there yet, or was made before any full-body frame had arrived, is
        :class:`~bench.tasks.streaming.TooLate`."""
        from bench.tasks.streaming import TooLate, hold_rows

        start = self.protocol.past_frames
        held = hold_rows(prediction, used)
        if held.joints3d is not None and not np.isfinite(held.joints3d[start:]).all():
            raise TooLate(f"episode {episode.id!r}: a scored frame (from frame {start} on) has no complete output "
                          "yet at this compute time: it exceeds the history before scoring starts")
        return held

    def __init__(self, protocol: FusionProtocol | None = None):
        self.protocol = protocol or FusionProtocol()
        names = {m.name for m in self.spec.metrics}
        for d in self.protocol.delays:
            if f"mpjpe@{_ms(d)}" not in names:
                raise ConfigError(f"fusion protocol delay {d} s has no declared metric mpjpe@{_ms(d)}")

    def protocol_hash(self) -> str:
        """Everything that decides the numbers: the inputs and the scoring."""
        return stable_hash({"task": "fusion", "v": 3, **asdict(self.protocol)})

    def inputs_hash(self) -> str:
        """What ``prepare`` depends on: stored predictions can be re-scored while this stays the same."""
        p = self.protocol
        return stable_hash({"task": "fusion", "v": 1, "fps": p.fps, "delays": p.delays, "upper": asdict(p.upper),
                            "full": asdict(p.full)})

    def adapt_layout(self, episodes: Sequence[Episode], target: Skeleton) -> list[Episode]:
        """Episodes of another joint layout as ``target`` (pre-training on AIST++ for the D-LSAM set, paper 001
        4.2): the ground truth is retargeted (:func:`bench.geometry.skeletons.retarget`); recorded streams and per-joint
        confidences are dropped, so :meth:`prepare` simulates the streams in the target layout."""
        out = []
        for ep in episodes:
            if ep.joints3d is None:
                raise ConfigError(f"episode {ep.id!r} of {ep.dataset} has no joints3d to retarget")
            out.append(replace(ep, skeleton=target, joints3d=retarget(ep.joints3d, ep.skeleton, target), streams=(),
                               confidence=None, joints2d=None, meta={**ep.meta, "retargeted_from": ep.skeleton.name}))
        return out

    def prepare(self, episodes: Sequence[Episode], seed: int) -> list[Episode]:
        """One episode per (sequence, delay), resampled to the protocol rate, with 'upper' and 'full' streams.

        Recorded streams (the D-LSAM release's IOBT and TDPT) are used as they are, the full-body one given the
        protocol's delay; where a dataset has none, the sensor models simulate them from the ground truth.
        """
        out = []
        for ep in episodes:
            base = resample_episode(ep, self.protocol.fps)
            if base.num_frames <= self.protocol.past_frames:
                raise ConfigError(f"episode {ep.id!r} has {base.num_frames} frames at {self.protocol.fps} fps; "
                                  f"the fusion protocol needs more than {self.protocol.past_frames}")
            recorded = {s.name: s for s in base.streams}
            for d in self.protocol.delays:
                if "upper" in recorded and "full" in recorded:
                    upper, full = recorded["upper"], replace(recorded["full"], delay=d)
                else:
                    upper = self.protocol.upper.stream(base, seed)
                    full = replace(self.protocol.full, delay=d).stream(base, seed)
                out.append(replace(base, id=f"{ep.id}@{_ms(d)}", streams=(upper, full), source_id=ep.id,
                                   condition={"delay": _ms(d)}))
        return out

    # (metric prefix, joints, root-relative?) — paper 001's code centres every stream and the truth on the root
    # (Hips) and keeps the root's zero error in the mean; the absolute variants are what a robot acts on.
    _VARIANTS = (("mpjpe", "all", True), ("mpjpe_abs", "all", False), ("mpjpe_unseen", "unseen", False))

    def score(self, episodes: Sequence[Episode], predictions: Sequence[Prediction], seed: int) -> list[MetricValue]:
        by_id = {p.episode_id: p for p in predictions}
        start = self.protocol.past_frames
        specs = {m.name: m for m in self.spec.metrics}
        results = []
        categories = sorted({str(ep.labels.get("category", "")) for ep in episodes})
        for d in self.protocol.delays:
            tag = _ms(d)
            scored = [(ep, self._errors(ep, by_id.get(ep.id), start)) for ep in episodes
                      if ep.condition.get("delay") == tag]
            if not scored:
                continue  # a subset of the prepared episodes (e.g. --limit) may leave out a delay
            groups = [("", scored, self._VARIANTS)]
            if len(categories) > 1:  # paper 001 reports each category (daily, dance, sport) separately
                groups += [(f"[{c}]", [(ep, err) for ep, err in scored if str(ep.labels.get("category", "")) == c],
                            self._VARIANTS[:1]) for c in categories]
            for suffix, members, variants in groups:
                for prefix, subset, rr in variants:
                    results.append(self._pooled(members, prefix, subset, rr, tag, suffix, specs, start, seed))
        if not results:
            raise MethodError(f"no fusion episodes to score (expected labels delay in "
                              f"{', '.join(_ms(d) for d in self.protocol.delays)})")
        order = {m.name: i for i, m in enumerate(self.spec.metrics)}
        return sorted(results, key=lambda m: (order[m.name.split("[")[0]], m.name))

    def _pooled(self, members, prefix, subset, rr, tag, suffix, specs, start, seed) -> MetricValue:
        """MPJPE pooled over frames x joints of ``members`` ((episode, errors) pairs), with a bootstrap CI over
        episodes: the independent unit (consecutive segments of one recording are correlated, so resampling them
        would understate the spread). The root-relative all-joint metric keeps its per-episode scores."""
        ids = [ep.source_id or ep.id for ep, _ in members]
        e = [err[(subset, rr)] for _, err in members]                    # (N, Js) metres per episode
        sums_a = np.array([x.sum() for x in e], dtype=float)
        counts_a = np.array([x.size for x in e], dtype=float)
        spec = specs[f"{prefix}@{tag}"]
        per_unit = None
        if prefix == "mpjpe" and not suffix:
            lo, hi, per_unit = bootstrap_mean_units(ids, sums_a, counts_a, seed=seed,
                                                    resamples=self.protocol.bootstrap_resamples)
        else:
            lo, hi = bootstrap_mean_ci(sums_a, counts_a, seed=seed, resamples=self.protocol.bootstrap_resamples)
        return MetricValue(
            name=spec.name + suffix, value=float(sums_a.sum() / counts_a.sum()), direction=spec.direction,
            unit=spec.unit, n=len(sums_a), ci_low=lo, ci_high=hi, unit_of_analysis="episode", per_unit=per_unit,
            protocol=(("root-relative (each pose minus its skeleton's root; root error 0 kept)"
                       if rr else "absolute (world frame, no alignment)")
                      + f"; {'all joints' if subset == 'all' else 'joints outside the real-time stream'}"
                      + (f"; category {suffix[1:-1]}" if suffix else "")
                      + f"; frames from {start} on at {self.protocol.fps:g} fps; mean over frames x joints"),
        )

    @staticmethod
    def _errors(ep: Episode, pred: Prediction | None, start: int) -> dict[tuple[str, bool], np.ndarray]:
        """Per-joint errors ``(N, Js)`` of one episode for every (joint subset, root-relative) variant."""
        if pred is None or pred.joints3d is None:
            raise MethodError(f"no joints3d prediction for episode {ep.id!r}")
        if pred.joints3d.shape != ep.joints3d.shape:
            raise MethodError(f"episode {ep.id!r}: expected a prediction of shape {ep.joints3d.shape}, "
                              f"got {pred.joints3d.shape}")
        p, t = pred.joints3d[start:], ep.joints3d[start:]
        unseen = np.setdiff1d(np.arange(ep.skeleton.num_joints), ep.stream("upper").joint_index)
        try:
            abs_err = per_joint_errors(p, t)
            rr_err = per_joint_errors(root_relative(p, ep.skeleton), root_relative(t, ep.skeleton))
        except MetricError as exc:
            raise MethodError(f"episode {ep.id!r}: {exc}") from None
        return {("all", True): rr_err, ("all", False): abs_err, ("unseen", False): abs_err[:, unseen]}
