"""Scorers for prediction files made outside the harness: ``bench score NAME GT RESULTS [--json]``.

``SCORERS[name](gt_path, results_path)`` returns the named numbers in their reference order;
:func:`format_text` renders them as the reference tool prints them. Importing this module imports numpy only.
Timing entry point: ``python -m bench.score coco-keypoints GT.json RESULTS.json [--json]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Callable

from bench.errors import BenchError, ConfigError

__all__ = ["SCORERS", "score_coco_keypoints", "format_text"]


def score_coco_keypoints(gt_path: Path, results_path: Path) -> dict[str, float]:
    """The ten COCO keypoint numbers (AP, AP50, AP75, APm, APl, AR, AR50, AR75, ARm, ARl) of a results json."""
    from bench.io.coco_json import load_coco_keypoint_results, load_coco_keypoints_gt
    from bench.metrics.coco import evaluate_keypoints

    gt = load_coco_keypoints_gt(gt_path)
    return evaluate_keypoints(gt, load_coco_keypoint_results(results_path, gt)).as_dict()


SCORERS: dict[str, Callable[[Path, Path], dict[str, float]]] = {
    "coco-keypoints": score_coco_keypoints,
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
            raise ConfigError(f"usage: python -m bench.score {{{','.join(SCORERS)}}} GT RESULTS [--json]")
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
