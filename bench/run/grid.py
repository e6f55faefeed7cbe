"""Grids: many cells through an executor — a local process pool by default, or Ray for a cluster.

Cells are independent and idempotent (a cell whose record matches its key is skipped), so a grid that was
killed part-way resumes by running it again: only the missing cells run. Aggregation (leaderboards) is a
separate, cheap step over the store.

>>> from bench.run.runner import Cell
>>> cells = expand(["ekf", "hold-last"], ["aistpp"], seeds=[0, 1], task="fusion")
>>> [(c.method, c.seed) for c in cells]
[('ekf', 0), ('ekf', 1), ('hold-last', 0), ('hold-last', 1)]
"""

from __future__ import annotations

import os
import re
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable, Iterable, Sequence

from bench.core.errors import BenchError, ConfigError
from bench.core.files import atomic_write_bytes
from bench.run.store import Store, cell_stem
from bench.run.plugins import load_plugins
from bench.run.runner import Cell, fits, planned
from bench.run.zoo import ZOO_PRESET, ZooMissing

__all__ = ["CellOutcome", "expand", "fitting", "run_grid", "grid_summary", "EXECUTORS"]

EXECUTORS = ("local", "ray")


@dataclass(frozen=True, slots=True)
class CellOutcome:
    cell: Cell
    status: str            # "ran", "skipped" or "failed"
    record: str | None     # record path relative to the store root
    error: str | None = None


def expand(methods: Iterable[str], datasets: Iterable[str], *, seeds: Iterable[int] = (0,), task: str | None = None,
           split: str | None = None, limit: int | None = None) -> list[Cell]:
    """The cartesian product of methods x datasets x seeds as cells, in a stable order."""
    return [Cell(method=m, dataset=d, task=task, split=split, seed=s, limit=limit)
            for m in methods for d in datasets for s in seeds]


def over_seeds(cells: Iterable[Cell], seeds: Sequence[int]) -> list[Cell]:
    """Each cell at every seed in ``seeds`` where its method is ``seeded`` (its output depends on the seed), else
    once at seed 0 (every seed gives its predictions), in a stable order: cell by cell, seed by seed."""

    from bench.methods.registry import methods

    load_plugins()
    out: list[Cell] = []
    for cell in cells:
        if getattr(methods.get(cell.method), "seeded", False):
            out.extend(replace(cell, seed=s) for s in seeds)
        else:
            out.append(replace(cell, seed=0))
    return out


def fitting(cells: Iterable[Cell]) -> tuple[list[Cell], list[tuple[Cell, str]]]:
    """``(cells that can run, [(cell, why not)])``, decided before anything runs: a method and a dataset with no
    task in common are left out, and so is a ``--preset zoo`` cell at a seed the zoo holds no checkpoint for
    (``bench train`` makes one); an unknown name is an error, as everywhere."""
    ok, skipped = [], []
    for cell in cells:
        why = fits(cell)
        if why is None and cell.preset == ZOO_PRESET:
            try:
                planned(cell)
            except ZooMissing as exc:
                why = str(exc)
        if why is None:
            ok.append(cell)
        else:
            skipped.append((cell, why))
    return ok, skipped


def _run_one(cell: Cell, store_root: str, force: bool, data_root: str | None) -> CellOutcome:
    """Executed in a worker: run the cell; a user-facing failure becomes an outcome, not a crash."""
    from bench.run.runner import run_cell

    store = Store(store_root)
    try:
        res = run_cell(cell.method, cell.dataset, task=cell.task, split=cell.split, seed=cell.seed,
                       limit=cell.limit, store=store, force=force, data_root=data_root, preset=cell.preset,
                       pretrain=cell.pretrain, stream=cell.stream)
    except BenchError as exc:
        return CellOutcome(cell, "failed", None, f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # a method bug: record it with its traceback and let the grid go on
        return CellOutcome(cell, "failed", None,
                           f"{type(exc).__name__}: {exc}\n{''.join(traceback.format_exception(exc)[-6:])}")
    return CellOutcome(cell, "skipped" if res.skipped else "ran", str(res.path.relative_to(store.root)))


def _record_failure(store: Store, outcome: CellOutcome) -> None:
    """--keep-going: a failed cell leaves a note in failures/, never a record (leaderboards ignore it)."""
    import json

    c = outcome.cell
    # the record's stem, with the task and split as asked (the cell failed before resolving them)
    name = cell_stem(c.task or "auto", c.dataset, c.split or "default", c.method, c.seed, preset=c.preset,
                     limit=c.limit, pretrain=c.pretrain)
    # names come from the command line: only [A-Za-z0-9._-] reach the file name, so it stays in failures/
    name = re.sub(r"\.\.+", "_", re.sub(r"[^A-Za-z0-9._-]", "_", name)).lstrip(".")[:200] + ".json"
    blob = json.dumps({"cell": asdict(c), "error": outcome.error}, indent=2, sort_keys=True) + "\n"
    atomic_write_bytes(store.root / "failures" / name, blob.encode())


def run_grid(cells: Sequence[Cell], *, store: Store | str | Path | None = None, executor: str = "local",
             workers: int | None = None, address: str | None = None, force: bool = False, keep_going: bool = False,
             data_root: str | Path | None = None,
             on_outcome: Callable[[CellOutcome], None] | None = None) -> list[CellOutcome]:
    """Run ``cells``; returns one outcome per cell in the order given.

    ``executor="local"`` uses a process pool of ``workers`` (default: the CPU count; 1 runs in-process);
    ``executor="ray"`` submits one Ray task per cell the store lacks to the cluster at ``address`` (None: a
    private local Ray cluster started for this grid, never one another Ray user left running); workers run in
    scratch folders and return their results, which the driver stores as they arrive (:mod:`bench.run.remote`).
    Without ``keep_going`` the first failure raises after the cells already running have finished.
    """
    store = store if isinstance(store, Store) else Store(store)
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}; expected one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {workers}")
    root = str(store.root)
    dr = None if data_root is None else str(data_root)
    outcomes: dict[int, CellOutcome] = {}

    def done(i: int, outcome: CellOutcome) -> None:
        outcomes[i] = outcome
        if outcome.status == "failed" and keep_going:
            _record_failure(store, outcome)
        if on_outcome is not None:
            on_outcome(outcome)

    if executor == "ray":
        _run_ray(cells, store, force, dr, workers, address, done)
    elif (workers or os.cpu_count() or 1) == 1 or len(cells) <= 1:
        for i, cell in enumerate(cells):
            done(i, _run_one(cell, root, force, dr))
            if outcomes[i].status == "failed" and not keep_going:
                break
    else:
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            futures = {pool.submit(_run_one, cell, root, force, dr): i for i, cell in enumerate(cells)}
            for fut in as_completed(futures):
                done(futures[fut], fut.result())
    failed = [o for o in outcomes.values() if o.status == "failed"]
    if failed and not keep_going:
        first = failed[0]
        raise BenchError(f"cell {first.cell.method} on {first.cell.dataset} (seed {first.cell.seed}) failed: "
                         f"{first.error.splitlines()[0]}; --keep-going records failures and continues")
    return [outcomes[i] for i in sorted(outcomes)]


def grid_summary(outcomes: Sequence[CellOutcome], store: Store, wall_s: float,
                 about: dict[str, object] | None = None) -> dict[str, object]:
    """What a grid did, for ``bench grid --summary``: its wall time (``bench grid`` passes the whole command's:
    planning, which may generate simulated sets and load datasets, then the cells; ``planning_s`` the first part), per cell the status, the record's own wall
    time and how each fold's model was made (:func:`bench.run.checkpoints.record_fits`), and the folds counted by
    how ("trained", "loaded", "zoo", ...), and the checkpoint-cache files those folds read or wrote (count and
    bytes: what ``bench checkpoints pack`` over the grid's records gathers; ``shipped``: how many of them were
    read from the shipped checkpoints, :mod:`bench.core.shipped`). ``inference_only`` is True when no fold of a cell that ran was trained
    (every model loaded from the checkpoint cache or the zoo, or nothing to fit); cells skipped as already stored
    did not run and count apart."""
    from collections import Counter

    from bench.core.provenance import collect
    from bench.run.checkpoints import record_fits, summary

    cells, folds, files, shipped = [], Counter(), {}, set()
    for o in outcomes:
        row: dict[str, object] = {"method": o.cell.method, "dataset": o.cell.dataset, "task": o.cell.task,
                                  "split": o.cell.split, "seed": o.cell.seed, "preset": o.cell.preset,
                                  "pretrain": o.cell.pretrain, "stream": o.cell.stream, "status": o.status,
                                  "record": o.record, "wall_s": None, "fits": None}
        if o.record is not None:
            rec = store.get(Path(o.record).stem)
            if rec is not None:
                fits = record_fits(rec)
                row["wall_s"] = rec.provenance.get("wall_time_s")
                row["fits"] = summary(fits)
                if o.status == "ran" and fits is not None:
                    folds.update(str(f.get("how")) for f in fits)
                    for entry in (e for f in fits for e in f.get("files", []) if e.get("file")):
                        files[entry["file"]] = entry.get("bytes") or 0
                        if entry.get("source") == "shipped":
                            shipped.add(entry["file"])
        if o.status == "failed":
            row["error"] = (o.error or "").splitlines()[0] if o.error else None
        cells.append(row)
    status = Counter(o.status for o in outcomes)
    return {"what": "bench grid", **(about or {}), "wall_s": round(wall_s, 3), "cells": cells,
            "status": dict(sorted(status.items())), "folds": dict(sorted(folds.items())),
            "checkpoints": {"files": len(files), "bytes": int(sum(files.values())), "shipped": len(shipped)},
            "inference_only": status.get("ran", 0) > 0 and folds.get("trained", 0) == 0 and folds.get("mixed", 0) == 0
            and status.get("failed", 0) == 0,
            "machine": {k: v for k, v in collect(wall_s).items() if k not in ("argv", "wall_time_s")}}


def _sources(cell: Cell, data_root: str | None):
    """Plan ``cell`` on the driver: its stem and key (for the skip check) and where its data can come from."""
    from bench.datasets.registry import datasets
    from bench.run.remote import DataSource
    from bench.run.runner import planned

    stem, key, root, synthetic = planned(cell, data_root)
    data = DataSource(cell.dataset, str(root), key.dataset_revision, synthetic)
    pre = None
    if key.pretrain is not None:
        entry = key.pretrain
        pre = DataSource(entry.dataset, str(datasets.get(entry.dataset)().root), entry.dataset_revision,
                         bool(entry.synthetic))
    return stem, key, data, pre


def _run_ray(cells: Sequence[Cell], store: Store, force: bool, data_root: str | None, workers: int | None,
             address: str | None, done: Callable[[int, CellOutcome], None]) -> None:
    """The module doc of :mod:`bench.run.remote`: plan on the driver, submit what the store lacks, store each
    result as it arrives."""
    try:
        import ray
    except ImportError:
        raise ConfigError("the ray executor needs Ray: pip install 'hri-bench[ray]'") from None
    from bench.run.remote import pack_folder, run_remote, store_remote_result

    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        else:   # a private local cluster, whatever RAY_ADDRESS or a leftover /tmp/ray/ray_current_cluster says
            ray.init(address="local", num_cpus=workers or os.cpu_count(), include_dashboard=False,
                     log_to_driver=False)
    try:
        # a lost worker node costs its cell one retry (Ray resubmits a task whose worker died), not the grid
        task = ray.remote(num_cpus=1, max_retries=1, retry_exceptions=False)(run_remote)
        shipped: dict[str, object] = {}
        pending: dict[object, tuple[int, Cell, str]] = {}
        for i, cell in enumerate(cells):
            try:
                stem, key, data, pre = _sources(cell, data_root)
            except BenchError as exc:
                done(i, CellOutcome(cell, "failed", None, f"{type(exc).__name__}: {exc}"))
                continue
            if not force and store.matches(stem, key):        # stored already: never submitted
                done(i, CellOutcome(cell, "skipped", str(store.record_path(stem).relative_to(store.root))))
                continue
            for src in (data, pre):
                if src is not None and not src.synthetic and src.name not in shipped:
                    shipped[src.name] = ray.put(pack_folder(Path(src.driver_root)))
            data = replace(data, shipped=shipped.get(data.name))
            pre = None if pre is None else replace(pre, shipped=shipped.get(pre.name))
            pending[task.remote(cell, data, pre)] = (i, cell, stem)
        while pending:                            # each result stored as it arrives (the caller's done())
            ready, _ = ray.wait(list(pending), num_returns=1)
            i, cell, stem = pending.pop(ready[0])
            try:
                res = ray.get(ready[0])
            except Exception as exc:              # the task died twice (node lost, worker crashed): this cell fails
                done(i, CellOutcome(cell, "failed", None, f"{type(exc).__name__}: {exc}".splitlines()[0]))
                continue
            if res.status != "ran":
                done(i, CellOutcome(cell, "failed", None, res.error))
                continue
            try:
                path = store_remote_result(store, res, stem)
            except BenchError as exc:
                done(i, CellOutcome(cell, "failed", None, f"{type(exc).__name__}: {exc}"))
            else:
                done(i, CellOutcome(cell, "ran", str(path.relative_to(store.root))))
    finally:
        if started_here:
            ray.shutdown()
