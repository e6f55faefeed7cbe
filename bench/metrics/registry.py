"""The metric registry: every metric by name, each described once (where its :class:`~bench.metrics.base.Metric`
is defined). Function metrics come from the metric modules; the names tasks report without one function behind
them from :mod:`bench.metrics.reported`. Tasks declare their metrics by these names (:data:`bench.tasks.TASKS`).

>>> metrics.get("oks_ap").unit, metrics.get("mpjpe@100ms").direction
('fraction', 'lower')
"""

from __future__ import annotations

from bench.core.registry import Registry
from bench.metrics import angles, classification, coco, curves, pck, pose3d, tracking
from bench.metrics.base import Metric
from bench.metrics.reported import REPORTED

__all__ = ["metrics", "metric_specs"]

metrics: Registry[Metric] = Registry("metric")
for _m in (pose3d.MPJPE, pose3d.PA_MPJPE, pose3d.N_MPJPE, pose3d.MPJVE, *coco.COCO_KEYPOINT_METRICS, pck.PCKH,
           pck.PCK, angles.ANGLE_RMSE, angles.ANGLE_DETECTION_RATE, classification.ACCURACY,
           classification.MEAN_CLASS_ACCURACY, classification.MACRO_F1, classification.TOP5_ACCURACY,
           tracking.CLEAR_MOTA, tracking.MOTP, tracking.IDENTITY_F1, tracking.POSE_MOTA,
           curves.ACTION_TRACKING_ACCURACY, curves.POSE_CURVE_FIT_RATE, curves.DTW, curves.NORMALISED_DTW, *REPORTED):
    metrics.register(_m.name, _m, description=_m.description)


def metric_specs(*names: str) -> tuple:
    """The :class:`~bench.core.types.MetricSpec` of each registered metric ``names`` (a task's declaration)."""
    return tuple(metrics.get(n).spec for n in names)
