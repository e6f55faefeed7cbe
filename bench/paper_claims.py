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


def claims_for(task: str) -> list[Claim]:
    return [c for c in CLAIMS if c.task == task]
