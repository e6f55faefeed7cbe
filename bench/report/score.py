"""Scorers for prediction files made outside the harness: ``bench score NAME GT RESULTS [--json]``.

``SCORERS[name](gt_path, results_path)`` returns the named numbers in their reference order;
:func:`format_text` renders them as the reference tool prints them. Importing this module imports numpy only.
Timing entry point: ``python -m bench.report.score coco-keypoints GT.json RESULTS.json [--json]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Callable

from bench.core.errors import BenchError, ConfigError

__all__ = ["SCORERS", "score_coco_keypoints", "score_mpii", "format_text"]


def score_coco_keypoints(gt_path: Path, results_path: Path) -> dict[str, float]:
    """The ten COCO keypoint numbers (AP, AP50, AP75, APm, APl, AR, AR50, AR75, ARm, ARl) of a results json."""
    from bench.io.coco_json import load_coco_keypoint_results, load_coco_keypoints_gt
    from bench.metrics.coco import evaluate_keypoints

    gt = load_coco_keypoints_gt(gt_path)
    return evaluate_keypoints(gt, load_coco_keypoint_results(results_path, gt)).as_dict()


def score_mpii(gt_path: Path, pred_path: Path) -> dict[str, float]:
    """MPII PCKh of a ``pred.mat`` against ``mpii_gt_val.mat``, as HRNet's ``lib/dataset/mpii.py::evaluate`` and
    MMPose's ``MpiiPCKAccuracy`` compute it: head size 0.6 x the head-box diagonal, correct iff ``d <= thr``
    (HRNet; MMPose uses ``<``, which differs only on exact ties), per-joint values in percent.

    Keys: the seven groups and ``Mean`` (joint-count weighted over the 14 joints without pelvis and thorax: HRNet's
    and MMPose's mean) at 0.5; ``Mean (unweighted)``: the plain mean of those 14 per-joint values (the original
    evaluation scripts' mean); ``Mean@0.1``: the weighted mean at threshold 0.1; ``Mean@0.1 (HRNet)``: what HRNet
    prints as Mean@0.1, which is ``pckAll[11]``, threshold 0.11; then ``PCKh@0.5[joint]`` and ``PCKh@0.1[joint]``.
    """
    import numpy as np

    from bench.io.mpii_mat import MPII_MAT_JOINTS, read_mpii_gt, read_mpii_preds
    from bench.metrics.pck import MPII_MEAN_EXCLUDED, head_size_from_boxes, pckh

    gt = read_mpii_gt(gt_path)
    preds = read_mpii_preds(pred_path, gt.num_persons)
    head = head_size_from_boxes(gt.head_boxes.reshape(-1, 4))
    visible = ~gt.missing
    at = {thr: pckh(preds, gt.joints, visible, head, thr=thr, convention="hrnet") for thr in (0.5, 0.1, 0.11)}
    r = at[0.5]
    keep = [j for j in range(16) if j not in MPII_MEAN_EXCLUDED]
    out: dict[str, float] = {**r.groups, "Mean": r.mean, "Mean (unweighted)": float(np.nanmean(r.per_joint[keep])),
                             "Mean@0.1": at[0.1].mean, "Mean@0.1 (HRNet)": at[0.11].mean}
    for thr in (0.5, 0.1):
        out.update({f"PCKh@{thr}[{name}]": float(v) for name, v in zip(MPII_MAT_JOINTS, at[thr].per_joint)})
    return out


SCORERS: dict[str, Callable[[Path, Path], dict[str, float]]] = {
    "coco-keypoints": score_coco_keypoints,
    "mpii": score_mpii,
}

# (title, OKS label, area label) per key, as pycocotools' _summarizeKps prints them (all at maxDets 20).
_COCO_LINES = {
    "AP": ("Average Precision", "(AP)", "0.50:0.95", "all"),
    "AP50": ("Average Precision", "(AP)", "0.50", "all"),
    "AP75": ("Average Precision", "(AP)", "0.75", "all"),
    "APm": ("Average Precision", "(AP)", "0.50:0.95", "medium"),
    "APl": ("Average Precision", "(AP)", "0.50:0.95", "large"),
    "AR": ("Average Recall", "(AR)", "0.50:0.95", "all"),
    "AR50": ("Average Recall", "(AR)", "0.50", "all"),
    "AR75": ("Average Recall", "(AR)", "0.75", "all"),
    "ARm": ("Average Recall", "(AR)", "0.50:0.95", "medium"),
    "ARl": ("Average Recall", "(AR)", "0.50:0.95", "large"),
}


def format_text(stats: dict[str, float]) -> str:
    """``stats`` as pycocotools' summary lines (`` Average Precision  (AP) @[ IoU=0.50:0.95 | ... ] = 0.712``).

    Keys other than the ten COCO keypoint names are printed as ``name = value`` lines after them.
    """
    lines = []
    for key, value in stats.items():
        if key in _COCO_LINES:
            title, kind, iou, area = _COCO_LINES[key]
            lines.append(f" {title:<18} {kind} @[ IoU={iou:<9} | area={area:>6s} | maxDets={20:>3d} ] = {value:0.3f}")
        else:
            lines.append(f" {key} = {value:0.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in args
    args = [a for a in args if a != "--json"]
    try:
        if len(args) != 3:
            raise ConfigError(f"usage: python -m bench.report.score {{{','.join(SCORERS)}}} GT RESULTS [--json]")
        name, gt, res = args
        if name not in SCORERS:
            raise ConfigError(f"unknown scorer {name!r} (known: {', '.join(SCORERS)})")
        stats = SCORERS[name](Path(gt), Path(res))
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(stats) if as_json else format_text(stats))
    return 0


if __name__ == "__main__":
    sys.exit(main())
