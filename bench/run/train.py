"""``bench train``: a method trained step by step into the model zoo (:mod:`bench.run.zoo`), resumable.

Training runs the method's :class:`bench.methods.base.Training` step by step. Every ``save_every_s`` seconds
(and on Ctrl-C or SIGTERM) it writes ``<stem>.resume.pt`` atomically: the training state plus the curve so far;
the same command run again continues from there, and the steps it takes are those of an uninterrupted run
(checked in tests/test_zoo.py). At the end it publishes checkpoint, curve CSV and card (the card last); the
CLI draws the curve.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import signal
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Callable, Mapping

from bench.core import safe_io
from bench.core.errors import ConfigError
from bench.core.files import atomic_write_bytes
from bench.core.provenance import collect
from bench.methods.base import Method, config_hash
from bench.run.runner import preset_config, resolve_task
from bench.run.zoo import ZOO_PRESET, ZooEntry, zoo_root, zoo_stem

__all__ = ["TrainResult", "train"]

_RESUME_FORMAT = 1
_ERR = safe_io.file_error(ConfigError)


@dataclass(frozen=True, slots=True)
class TrainResult:
    entry: ZooEntry
    resumed_at: int          # the step the run continued from (0: a fresh run)
    steps_run: int           # steps this invocation took


def _training_config(method_cls: type[Method], preset: str | None, steps: int | None) -> Any:
    config = preset_config(method_cls, preset) or method_cls.Config()
    if steps is not None:
        names = {f.name for f in fields(config)}
        if "steps" not in names:
            raise ConfigError(f"method {method_cls.name!r}: its config has no 'steps' to set with --steps")
        if steps < 1:
            raise ConfigError(f"--steps must be at least 1, got {steps}")
        config = replace(config, steps=steps, **({"epochs": 0} if "epochs" in names else {}))
    return config


def _signals_as_interrupt() -> Callable[[], None]:
    """SIGTERM raises KeyboardInterrupt (as Ctrl-C does) so the loop saves before it stops; returns the undo."""
    try:
        previous = signal.signal(signal.SIGTERM, signal.default_int_handler)
    except ValueError:                               # not the main thread: leave signals alone
        return lambda: None
    return lambda: signal.signal(signal.SIGTERM, previous)


def _training_split(ds, task_default: str) -> str:
    """The split a zoo model learns from when none is named: the task's default where it has a training side,
    else the dataset's one single-fold split that has one (dance-sim: random-80-20, its 'test' being test-only)."""
    default = ds.resolve_split(None, task_default)
    folds = ds.folds(default)
    if len(folds) == 1 and folds[0][0]:
        return default
    trainable = [name for name in ds.split_protocols() if len(f := ds.folds(name)) == 1 and f[0][0]]
    if len(trainable) == 1:
        return trainable[0]
    return default       # none or several: the check below names the splits to choose from


def train(method: str, dataset: str, *, split: str | None = None, preset: str | None = ZOO_PRESET, seed: int = 0,
          steps: int | None = None, device: str = "cpu", zoo_dir: Path | None = None,
          data_root: str | Path | None = None, save_every_s: float = 60.0,
          on_step: Callable[[int, int, float], None] | None = None) -> TrainResult:
    """Train ``method`` on the training side of ``dataset``'s ``split`` into the zoo, resuming a saved run.

    ``on_step(done, total, loss)`` is called after every step (the CLI's progress bar)."""
    import torch

    from bench.datasets.registry import datasets
    from bench.methods.registry import methods
    from bench.run.plugins import load_plugins
    from bench.tasks import get_task, task_impl

    if device not in ("cpu", "cuda"):
        raise ConfigError(f"--device expects cpu or cuda, got {device!r}")
    if device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("--device cuda: torch sees no CUDA device on this machine (run it where one is lent)")
    load_plugins()
    method_cls = methods.get(method)
    config = _training_config(method_cls, preset, steps)
    dataset_cls = datasets.get(dataset)
    task = resolve_task(method_cls, None, dataset_cls)
    ds = dataset_cls(root=data_root)
    split_name = split if split is not None else _training_split(ds, get_task(task).default_split)
    folds = ds.folds(split_name)
    if len(folds) != 1 or not folds[0][0]:
        raise ConfigError(f"bench train: split {split_name!r} of {dataset} has {len(folds)} fold(s)"
                          f"{'' if len(folds) != 1 else ' and no training side'}; a zoo model trains on the one "
                          f"training side of a single-fold split (splits: {', '.join(ds.split_protocols())})")
    train_eps = task_impl(task).prepare(folds[0][0], seed)
    model = method_cls(config, seed=seed)
    preset_name = preset or "default"
    zoo_dir = zoo_root(zoo_dir)
    stem = zoo_stem(method_cls.name, dataset, preset_name, seed)
    resume_path = zoo_dir / f"{stem}.resume.pt"
    header = {"format": _RESUME_FORMAT, "method": method_cls.name, "method_version": method_cls.version,
              "config_hash": config_hash(model), "dataset": dataset, "dataset_revision": ds.revision,
              "split": split_name, "seed": seed, "train_ids": [ep.id for ep in train_eps]}
    run = model.training(train_eps, task, device)
    curve: list[tuple[int, float, float, float]] = []     # (step, loss, lr, wall seconds since the run began)
    wall_before = 0.0
    resumed_at = 0
    if resume_path.exists():
        blob = _read_resume(resume_path)
        if blob["header"] != header:
            diff = next(k for k in header if blob["header"].get(k) != header[k])
            raise ConfigError(f"{resume_path}: a saved run with other settings ({diff}: {blob['header'].get(diff)!r:.60} "
                              f"here {header[diff]!r:.60}); delete it to start afresh")
        with run.context():
            run.restore(blob["training"])
        curve = [tuple(r) for r in blob["curve"]]
        wall_before, resumed_at = float(blob["wall_s"]), run.done

    t0 = time.perf_counter()
    last_save = t0

    def save() -> None:
        state = {"header": header, "training": run.state(), "curve": [list(r) for r in curve],
                 "wall_s": wall_before + time.perf_counter() - t0}
        buf = io.BytesIO()
        torch.save(state, buf)
        atomic_write_bytes(resume_path, buf.getvalue())

    undo = _signals_as_interrupt()
    try:
        with run.context():
            while run.done < run.total_steps:
                lr = run.lr()
                loss = run.step()
                curve.append((run.done, loss, lr, round(wall_before + time.perf_counter() - t0, 3)))
                if on_step is not None:
                    on_step(run.done, run.total_steps, loss)
                if time.perf_counter() - last_save >= save_every_s and run.done < run.total_steps:
                    save()
                    last_save = time.perf_counter()
    except KeyboardInterrupt:
        save()
        raise
    finally:
        undo()
    run.finish()
    wall = wall_before + time.perf_counter() - t0
    entry = _publish(model, zoo_dir, stem, header, preset_name, config, curve, wall, device, len(train_eps))
    resume_path.unlink(missing_ok=True)
    return TrainResult(entry, resumed_at, run.done - resumed_at)


def _read_resume(path: Path) -> dict[str, Any]:
    import torch

    data = safe_io.read_bytes(path, kind="checkpoint", error=_ERR)
    try:
        blob = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - weights_only refuses code; anything else is corrupt
        raise ConfigError(f"{path}: expected a saved training run, it is unreadable ({type(exc).__name__}); "
                          f"delete it to start afresh") from None
    if not (isinstance(blob, dict) and {"header", "training", "curve", "wall_s"} <= set(blob)
            and isinstance(blob["header"], dict) and blob["header"].get("format") == _RESUME_FORMAT):
        raise ConfigError(f"{path}: expected a saved training run (format {_RESUME_FORMAT}); delete it to start afresh")
    return blob


def _publish(model: Method, zoo_dir: Path, stem: str, header: Mapping[str, Any], preset: str, config: Any,
             curve: list, wall: float, device: str, n_train: int) -> ZooEntry:
    """Checkpoint, curve CSV and card, each written atomically; the card last (it names the others' digest)."""
    data = model.checkpoint_bytes()
    ckpt = zoo_dir / f"{stem}.pt"
    atomic_write_bytes(ckpt, data)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["step", "loss", "lr", "wall_s"])
    w.writerows([s, repr(float(loss)), repr(float(lr)), wall_s] for s, loss, lr, wall_s in curve)
    atomic_write_bytes(zoo_dir / f"{stem}.curve.csv", buf.getvalue().encode())
    tail = [float(r[1]) for r in curve[-100:]]
    prov = collect(wall)
    card = {
        "method": header["method"], "method_version": header["method_version"], "preset": preset,
        "config": model.config_dict(), "config_hash": header["config_hash"],
        "dataset": header["dataset"], "dataset_revision": header["dataset_revision"], "split": header["split"],
        "split_side": "train", "train_episodes": n_train, "seed": header["seed"],
        "steps": len(curve), "batch_size": getattr(config, "batch_size", None),
        "samples_seen": len(curve) * int(getattr(config, "batch_size", 1) or 1),
        "loss_first_100": sum(float(r[1]) for r in curve[:100]) / max(1, min(100, len(curve))),
        "loss_last_100": sum(tail) / max(1, len(tail)),
        "wall_time_s": round(wall, 1), "device": device, "cpu": prov["cpu"], "cpu_count": prov["cpu_count"],
        "git_sha": prov["git_sha"], "git_dirty": prov["git_dirty"], "torch": prov["torch"], "date": prov["date"],
        "checkpoint": f"{stem}.pt", "curve": f"{stem}.curve.csv", "plot": f"{stem}.curve.png",
        "sha256": hashlib.sha256(data).hexdigest(), "size_bytes": len(data),
    }
    text = json.dumps(card, indent=1, sort_keys=True) + "\n"
    atomic_write_bytes(zoo_dir / f"{stem}.card.json", text.encode())
    return ZooEntry(ckpt, json.loads(text))                   # the card as it reads back (lists, not tuples)
