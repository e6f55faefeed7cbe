"""Parsing throughput of the CAD-60 and KARD skeleton text readers against a plain ``np.loadtxt`` reader.

The files are written by the adapters' own writers from seeded random poses: CAD-60, 8 sequences x 1,500 frames
of 171 comma-separated numbers (about 12 MB); KARD, 24 takes x 600 frames of 15 lines of 3 floats (about 12 MB).
Both readers parse the same files and must give identical arrays. Ours also validates every line (value counts,
trailing commas, the END line, finiteness) before it returns; the loadtxt reader checks nothing beyond what
loadtxt itself rejects.

Run: ``.venv/bin/python -m pytest benchmarks/test_parse_speed.py --benchmark-only -s``. MB/s of both and the
ratio are printed and kept in the benchmark's ``extra_info``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bench.datasets import cad60, kard
from bench.geometry.skeletons import CAD60, KARD15
from bench.core.types import Episode


def _poses(rng: np.random.Generator, t: int, j: int) -> np.ndarray:
    return rng.normal(0, 0.6, (t, j, 3)) + [0.0, 0.0, 2.5]           # (T, J, 3) metres, 2.5 m from the sensor


@pytest.fixture(scope="module")
def cad60_files(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp("cad60_speed")
    rng = np.random.default_rng(0)
    eps = []
    for i in range(8):
        q, _ = np.linalg.qr(rng.normal(size=(1500, 11, 3, 3)))
        eps.append(Episode(id=f"{i + 1:010d}", dataset="cad60", subject=f"Person{i % 4 + 1}", fps=30.0,
                           skeleton=CAD60, labels={"action": cad60.LABELS[i]}, joints3d=_poses(rng, 1500, 15),
                           confidence=np.ones((1500, 15)), meta={"orientations": q}))
    cad60.write(eps, root)
    return sorted(p for p in root.glob("data*/*.txt") if p.name != "activityLabel.txt")


@pytest.fixture(scope="module")
def kard_files(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp("kard_speed")
    rng = np.random.default_rng(1)
    eps = [Episode(id=f"t{i}", dataset="kard", subject=f"s{i % 10 + 1:02d}", fps=30.0, skeleton=KARD15,
                   labels={"action": kard.ACTIVITIES[i % 18]}, joints3d=_poses(rng, 600, 15)) for i in range(24)]
    kard.write(eps, root)
    return sorted(root.glob("*_realworld.txt"))


def _loadtxt_cad60(path: Path) -> np.ndarray:
    """The straightforward reader: loadtxt with the END line as a 'comment' and the empty 172nd column dropped."""
    table = np.loadtxt(path, delimiter=",", usecols=range(cad60.VALUES_PER_LINE), comments="END")
    return table[:, cad60._POS_COLS].reshape(len(table), 15, 3) / 1000.0


def _loadtxt_kard(path: Path) -> np.ndarray:
    return np.loadtxt(path).reshape(-1, 15, 3)            # the parse the KARD loaders use


def _compare(benchmark, best_of, label: str, files: list[Path], ours, reference) -> None:
    megabytes = sum(p.stat().st_size for p in files) / 1e6
    for p in files:
        np.testing.assert_array_equal(ours(p), reference(p))

    def run_ours() -> None:
        for p in files:
            ours(p)

    t_ref = best_of(lambda: [reference(p) for p in files], 3)
    benchmark.pedantic(run_ours, rounds=5, iterations=1, warmup_rounds=1)
    if benchmark.stats is None:   # --benchmark-disable: parity checked above, nothing timed
        return
    t_ours = benchmark.stats.stats.min
    ratio = t_ref / t_ours
    benchmark.extra_info.update(megabytes=megabytes, ours_mb_s=megabytes / t_ours, loadtxt_mb_s=megabytes / t_ref,
                                ratio=ratio)
    print(f"\n{label}: {len(files)} files, {megabytes:.1f} MB (best of runs)"
          f"\n  bench reader (validated)  {megabytes / t_ours:8.1f} MB/s"
          f"\n  np.loadtxt reader         {megabytes / t_ref:8.1f} MB/s   ratio {ratio:5.2f}x")
    assert ratio > 1


def test_cad60_parse_speed(benchmark, best_of, cad60_files: list[Path]) -> None:
    _compare(benchmark, best_of, "CAD-60 skeleton text", cad60_files, lambda p: cad60.read_skeleton(p).positions,
             _loadtxt_cad60)


def test_kard_parse_speed(benchmark, best_of, kard_files: list[Path]) -> None:
    _compare(benchmark, best_of, "KARD realworld text", kard_files, kard.read_joint_file, _loadtxt_kard)
