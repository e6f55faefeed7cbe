"""Parsing throughput of the CAD-60 and KARD skeleton text readers against a plain ``np.loadtxt`` reader.

The files are written by the adapters' own writers from seeded random poses: CAD-60, 8 sequences x 1,500 frames
of 171 comma-separated numbers (16.7 MB); KARD, 24 takes x 600 frames of 15 lines of 3 floats (6.6 MB). Both
readers parse the same files and must give identical arrays, bit for bit (checked under ``--benchmark-disable``
too). Ours also validates every line (value counts, trailing commas, the END line, finiteness) before it returns;
the loadtxt reader checks nothing beyond what loadtxt itself rejects.

Figures (``perf``, section "readers"): ``readers.cad60_ratio`` and ``readers.kard_ratio``, the loadtxt reader's
time over ours on those files (goal 5x, floor 3x), with both readers' MB/s; ``readers.cad60_growth`` and
``readers.kard_growth``, our time against file size (about 1, 10 and 100 MB: the writers' frame lines repeated),
expected linear.

Run: ``.venv/bin/python -m pytest benchmarks/test_parse_speed.py --benchmark-only -s``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from bench.datasets import cad60, kard
from bench.geometry.skeletons import CAD60, KARD15
from bench.core.types import Episode

GROWTH_MB = (1, 10, 100)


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


def _ours_cad60(path: Path) -> np.ndarray:
    return cad60.read_skeleton(path).positions                        # (T, 15, 3) m


def _loadtxt_cad60(path: Path) -> np.ndarray:
    """The straightforward reader: loadtxt with the END line as a 'comment' and the empty 172nd column dropped."""
    table = np.loadtxt(path, delimiter=",", usecols=range(cad60.VALUES_PER_LINE), comments="END")
    return table[:, cad60._POS_COLS].reshape(len(table), 15, 3) / 1000.0


def _loadtxt_kard(path: Path) -> np.ndarray:
    return np.loadtxt(path).reshape(-1, 15, 3)            # the parse the KARD loaders use


def _assert_identical(ours: np.ndarray, ref: np.ndarray) -> None:
    """Same shape and the same doubles bit for bit (-0.0 is not 0.0)."""
    assert ours.shape == ref.shape and ours.dtype == ref.dtype == np.float64
    np.testing.assert_array_equal(ours.view(np.uint64), ref.view(np.uint64))


def _compare(benchmark, perf, best_of, name: str, what: str, files: list[Path], ours: Callable,
             reference: Callable) -> None:
    megabytes = sum(p.stat().st_size for p in files) / 1e6
    for p in files:
        _assert_identical(ours(p), reference(p))
    benchmark.pedantic(lambda: [ours(p) for p in files], rounds=7, iterations=1, warmup_rounds=1)
    if benchmark.stats is None:   # --benchmark-disable: identity checked above, nothing timed
        return
    t_ref = best_of(lambda: [reference(p) for p in files], 5)
    t_ours = benchmark.stats.stats.min
    ratio = t_ref / t_ours
    ours_mb_s, ref_mb_s = megabytes / t_ours, megabytes / t_ref
    benchmark.extra_info.update(megabytes=megabytes, ours_mb_s=ours_mb_s, loadtxt_mb_s=ref_mb_s, ratio=ratio)
    print(f"\n{what}: {len(files)} files, {megabytes:.1f} MB (best of runs)"
          f"\n  bench reader (validated)  {ours_mb_s:8.1f} MB/s"
          f"\n  np.loadtxt reader         {ref_mb_s:8.1f} MB/s   ratio {ratio:5.2f}x (goal >= 5x)")
    perf.figure(f"readers.{name}_ratio", ratio, unit="x", goal=5.0, floor=3.0, section="readers",
                what=f"{what} reader ({len(files)} files, {megabytes:.1f} MB) vs a plain np.loadtxt reader",
                reference=f"np.loadtxt: {ref_mb_s:.1f} MB/s",
                detail={"ours_mb_s": ours_mb_s, "loadtxt_mb_s": ref_mb_s, "megabytes": megabytes})


def test_cad60_parse_speed(benchmark, perf, best_of, cad60_files: list[Path]) -> None:
    _compare(benchmark, perf, best_of, "cad60", "CAD-60 skeleton text", cad60_files, _ours_cad60, _loadtxt_cad60)


def test_kard_parse_speed(benchmark, perf, best_of, kard_files: list[Path]) -> None:
    _compare(benchmark, perf, best_of, "kard", "KARD realworld text", kard_files, kard.read_joint_file,
             _loadtxt_kard)


def _growth(benchmark, perf, best_of, name: str, what: str, source: Path, end: bytes, block: int, read: Callable,
            tmp_path: Path) -> None:
    """Our reader on the lines of ``source`` (all but ``end``), cycled in whole blocks of ``block`` lines to about 1,
    10 and 100 MB: each file must read as the source's rows cycled; the best of 3 reads is its time."""
    one = read(source)                                             # (rows, ...) rows = lines / rows_per_line
    text = source.read_bytes()
    lines = text[:len(text) - len(end)].splitlines(keepends=True)
    per_row = len(lines) // len(one)
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)       # timed below, best of 3 each
    sizes, seconds = [], []
    for mb in GROWTH_MB:
        n = max(block, round(mb * 1e6 * len(lines) / len(text) / block) * block)
        path = tmp_path / f"{name}_{mb}mb.txt"
        path.write_bytes(b"".join(lines * (n // len(lines)) + lines[:n % len(lines)]) + end)
        rows = n // per_row
        _assert_identical(read(path), np.concatenate([one] * (rows // len(one) + 1))[:rows])
        if benchmark.stats is not None:
            sizes.append(path.stat().st_size / 1e6)
            seconds.append(best_of(lambda: read(path), 3))
        path.unlink()
    if benchmark.stats is None:   # --benchmark-disable: the files' contents checked, nothing timed
        return
    print(f"\n{what}, time against size:" + "".join(f"\n  {mb:7.1f} MB  {s * 1e3:8.1f} ms  {mb / s:7.1f} MB/s"
                                                   for mb, s in zip(sizes, seconds)))
    perf.table(f"readers.{name}_growth", what=f"{what} reader time against file size", size="MB", sizes=sizes,
               seconds=seconds, section="readers", growth="linear")


def test_cad60_growth(benchmark, perf, best_of, cad60_files: list[Path], tmp_path: Path) -> None:
    _growth(benchmark, perf, best_of, "cad60", "CAD-60 skeleton text", cad60_files[0], b"END\n", 1, _ours_cad60,
            tmp_path)


def test_kard_growth(benchmark, perf, best_of, kard_files: list[Path], tmp_path: Path) -> None:
    _growth(benchmark, perf, best_of, "kard", "KARD realworld text", kard_files[0], b"", kard.LINES_PER_FRAME,
            kard.read_joint_file, tmp_path)
