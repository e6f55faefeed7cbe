"""Numbers the papers report, copied from their tables. Measured on the papers' own data, not ours.

Each claim names its paper file (../shared/papers index numbers), table and the conditions it was measured
under, so a leaderboard can show it beside our numbers without implying they are comparable one to one.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Claim", "CLAIMS", "claims_for"]


@dataclass(frozen=True, slots=True)
class Claim:
    task: str
    paper: str          # e.g. "001 (D-LSAM)"
    table: str          # e.g. "Table 2"
    method: str         # the paper's name for the method
    metric: str         # our metric name
    category: str       # the paper's category or condition
    value: float
    unit: str
    conditions: str     # what the paper measured on


_DLSAM = "Meta Quest 3 IOBT + TDPT smartphone tracker, multi-camera ground truth, 30 fps (the paper's own data)"


def _dlsam(table: str, metric: str, rows: dict[str, tuple[float, float, float]]) -> list[Claim]:
    return [Claim("fusion", "001 (D-LSAM)", table, method, metric, cat, v, "m", _DLSAM)
            for method, values in rows.items() for cat, v in zip(("daily", "dance", "sport"), values)]


CLAIMS: tuple[Claim, ...] = tuple(
    _dlsam("Table 2", "mpjpe@100ms", {"EKF": (0.0995, 0.1252, 0.1537), "D-LSPF": (0.1299, 0.1437, 0.1680),
                                      "D-LSAM (initial)": (0.0650, 0.1008, 0.1347)})
    + _dlsam("Table 3", "mpjpe@400ms", {"EKF": (0.1161, 0.2111, 0.1961), "D-LSPF": (0.1392, 0.1733, 0.1829),
                                        "D-LSAM (initial)": (0.0814, 0.1270, 0.1516)})
    + _dlsam("Table 5", "mpjpe@100ms", {"D-LSAM Method 4": (0.0582, 0.0953, 0.1157)})
    + _dlsam("Table 6", "mpjpe@400ms", {"D-LSAM Method 4": (0.0693, 0.1127, 0.1283)})
)


_P000 = "paper 000's self-built dance set and COCO (its own training and test protocol)"
_P002 = "paper 002's Task-6a (MOBOT) recordings of elderly patients, RGB-D, 8 gestures x 8 patients"
_P003 = "paper 003's own Kinect recordings and its KARD / CAD-60 protocol"


def _pct(v: float) -> float:
    return round(v / 100.0, 6)


CLAIMS += tuple(
    # paper 000, Table 1 (mAP as AP, %, and params/GFLOPs) and Table 2 (AP family on the self-built set)
    [Claim("keypoints2d", "000 (MC-HRNet-AM)", "Table 1", m, "oks_ap", ds, _pct(v), "fraction", _P000)
     for m, rows in {"HRNet-W32": (74.4, 85.1), "MobileNetV3-Large": (66.1, 79.2), "ViTPose": (75.8, 86.2),
                     "MC-HRNet-AM": (72.8, 88.5)}.items() for ds, v in zip(("COCO", "self-built"), rows)]
    + [Claim("keypoints2d", "000 (MC-HRNet-AM)", "Table 1", m, "pckh@0.5", ds, v, "%", _P000)
       for m, rows in {"HRNet-W32": (92.5, 95.3), "MobileNetV3-Large": (89.5, 91.8), "ViTPose": (93.1, 95.9),
                       "MC-HRNet-AM": (91.9, 96.4)}.items() for ds, v in zip(("COCO", "self-built"), rows)]
    + [Claim("keypoints2d", "000 (MC-HRNet-AM)", "Table 1", m, "robustness_ap_drop", "self-built", v, "%", _P000)
       for m, v in {"HRNet-W32": 7.8, "MobileNetV3-Large": 11.7, "ViTPose": 9.5, "MC-HRNet-AM": 4.2}.items()]
    + [Claim("keypoints2d", "000 (MC-HRNet-AM)", "Table 1", m, "params", "at 256x192", v * 1e6, "params", _P000)
       for m, v in {"HRNet-W32": 28.52, "MobileNetV3-Large": 3.26, "ViTPose": 20.17, "MC-HRNet-AM": 1.54}.items()]
    + [Claim("keypoints2d", "000 (MC-HRNet-AM)", "Table 1", m, "gflops", "at 256x192", v, "GFLOPs (as stated)", _P000)
       for m, v in {"HRNet-W32": 15.30, "MobileNetV3-Large": 0.54, "ViTPose": 10.28, "MC-HRNet-AM": 0.64}.items()]
    + [Claim("keypoints2d", "000 (MC-HRNet-AM)", "Table 2", m, f"oks_{k}", "self-built", _pct(v), "fraction", _P000)
       for m, vals in {"Resnet-50": (70.37, 90.45, 77.58, 75.73), "HRNet-W32": (75.15, 86.45, 69.37, 77.01),
                       "MobileNetV2": (67.05, 88.35, 74.26, 72.39), "ShuffleNetV2": (63.15, 84.45, 70.36, 68.51),
                       "Lite-HRNet": (69.95, 90.45, 77.16, 75.33), "Dite-HRNet": (70.85, 90.75, 78.06, 76.21),
                       "MC-HRNet-AM": (72.15, 92.55, 78.67, 77.06)}.items()
       for k, v in zip(("ap", "ap50", "ap75", "ar"), vals)]
    # paper 000, Table 3: keypoint accuracy / recall / F by tempo
    + [Claim("keypoints2d", "000 (MC-HRNet-AM)", "Table 3", m, f"keypoint_{k}", tempo, v, "%", _P000)
       for m, vals in {"Resnet-50": (74.35, 78.23, 75.48, 72.34, 75.36, 74.31),
                       "HRNet-W32": (77.47, 80.52, 79.21, 70.32, 70.23, 70.44),
                       "MobileNetV2": (82.25, 81.49, 81.71, 80.07, 79.32, 80.11),
                       "ShuffleNetV2": (84.36, 85.32, 84.38, 83.25, 82.43, 83.48),
                       "Lite-HRNet": (86.43, 87.25, 88.12, 87.12, 89.24, 88.75),
                       "Dite-HRNet": (85.31, 84.36, 87.12, 83.24, 81.16, 84.33),
                       "MC-HRNet-AM": (91.22, 90.32, 92.23, 90.47, 91.16, 90.52)}.items()
       for (k, tempo), v in zip([(k, t) for t in ("slow", "fast") for k in ("accuracy", "recall", "f")], vals)]
    # paper 000, Figure 8 text and Figure 7 text: tracking accuracy per action, pose-curve fit
    + [Claim("tracking", "000 (improved DETR + CMAC)", "Figure 8", "improved DETR", "tracking_accuracy", a, _pct(v),
             "fraction", _P000) for a, v in {"jump": 94.8, "spin": 93.4, "Thomas total spin": 96.12}.items()]
    + [Claim("tracking", "000 (improved DETR + CMAC)", "Figure 7", "improved DETR", "pose_curve_fit_rate",
             "single action", 0.94, "fraction (lower bound: 'over 94%')", _P000)]
    # paper 002, Table 1: joint-angle RMSE (degrees) at epsilon = 0.2 (detection rate 0.75)
    + [Claim("joint-angles", "002 (assistive vision)", "Table 1", m, f"rmse_{j}", "Task-6a", v, "deg", _P002)
       for m, vals in {"CPM (raw)": (16.16, 15.24, 24.51, 25.27, 20.29),
                       "CPM + denoising": (13.66, 14.23, 15.06, 16.48, 14.86)}.items()
       for j, v in zip(("left_knee", "right_knee", "left_hip", "right_hip", "mean"), vals)]
    # paper 002, Tables 2 and 4: gesture accuracy, average over patients
    + [Claim("action", "002 (assistive vision)", "Table 2", f"dense trajectories, combined, {enc}", "accuracy",
             "Task-6a gestures", _pct(v), "fraction", _P002)
       for enc, v in {"BoVW": 62.4, "VLAD": 67.6, "Fisher": 68.1}.items()]
    + [Claim("action", "002 (assistive vision)", "Table 4", "dense trajectories, combined, BoVW + bbox filter",
             "accuracy", "Task-6a gestures", 0.656, "fraction", _P002)]
    # paper 003, Table 2: skeleton CNN accuracy
    + [Claim("action", "003 (skeleton CNN)", "Table 2", "skeleton CNN", "accuracy", ds, _pct(v), "fraction", _P003)
       for ds, v in {"KARD": 95.0, "CAD-60": 83.19, "own service-robot set": 97.42}.items()]
)


def claims_for(task: str) -> list[Claim]:
    return [c for c in CLAIMS if c.task == task]
