"""Run one cell (task, dataset, split, method, seed): load, fit, predict, score, time, store.

>>> from bench.run.runner import run_cell                                    # doctest: +SKIP
>>> result = run_cell("ekf", "aistpp", task="fusion")                   # doctest: +SKIP
>>> result.record.metric("mpjpe@100ms").value                            # doctest: +SKIP

Kept as one module: planning a cell, executing it, and rebuilding a stored one (rescore, a streaming re-run)
share the plan, and each must build the cell exactly as the others do.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

from bench.methods.base import Method, config_hash
from bench.core.errors import ConfigError, MethodError, did_you_mean
from bench.metrics.latency import measure_latency
from bench.core.cache import fit_log
from bench.core.provenance import collect
from bench.methods.registry import methods
from bench.run.plugins import load_plugins
from bench.core.progress import progress_bar
from bench.datasets.registry import datasets
from bench.run.store import SCHEMA_VERSION, Store, cell_stem, stream_suffix
from bench.run.zoo import ZOO_PRESET, ZooEntry
from bench.tasks import get_task, task_impl
from bench.tasks.base import RESAMPLE_SEED
from bench.core.types import CellKey, Episode, Prediction, PretrainKey, RunRecord

__all__ = ["Cell", "CellResult", "LatencyProtocol", "planned", "prepared_episodes", "rerun_folds", "rerunner", "run_cell", "rescore",
           "resolve_task", "streamer"]


@dataclass(frozen=True, slots=True)
class Cell:
    """The unit of scheduling."""

    method: str
    dataset: str
    task: str | None = None      # None: the method's only task
    split: str | None = None     # None: the task's default split
    seed: int = 0
    limit: int | None = None     # first K test episodes only (smoke runs); part of the key
    preset: str | None = None    # a named config preset of the method, e.g. "full" (the paper's sizes)
    pretrain: str | None = None  # "DATASET" or "DATASET:SPLIT": learn from it before the cell's own folds
    stream: str | None = None    # a latency model ("measured", "fixed:MS", "scaled:K"): the streaming cell


@dataclass(frozen=True, slots=True)
class CellResult:
    record: RunRecord
    path: Path
    skipped: bool                 # True when the store already held a record with this key


@dataclass(frozen=True, slots=True)
class LatencyProtocol:
    warmup: int = 10
    iterations: int = 100
    threads: int = 1              # batch 1 on one thread: comparable across machines with more cores


def resolve_task(method_cls: type[Method], task: str | None, dataset_cls: type | None = None) -> str:
    """The task a cell runs: ``task`` if given, else the one task the method and the dataset have in common.

    Checked before any data is read: a method and a dataset with no task in common are one error naming the
    method's tasks and the dataset's (``dataset_cls.tasks``; None: the dataset cannot say before its files).
    """
    served = None if dataset_cls is None else dataset_cls.tasks
    if task is None:
        common = [t for t in method_cls.tasks if served is None or t in served]
        if not common:
            raise ConfigError(misfit(method_cls, dataset_cls))
        if len(common) != 1:
            raise ConfigError(f"method {method_cls.name!r} supports tasks {', '.join(common)}"
                              + ("" if dataset_cls is None else f" on dataset {dataset_cls.name!r}")
                              + "; choose one with --task")
        return common[0]
    get_task(task)
    if task not in method_cls.tasks:
        raise ConfigError(f"method {method_cls.name!r} does not support task {task!r} "
                          f"(it supports: {', '.join(method_cls.tasks)})")
    if served is not None and task not in served:
        raise ConfigError(f"dataset {dataset_cls.name!r} does not serve task {task!r} (it serves: {', '.join(served)})")
    return task


def misfit(method_cls: type[Method], dataset_cls: type) -> str:
    """Why a method cannot run on a dataset: their tasks, side by side."""
    return (f"{method_cls.name} is a {' / '.join(method_cls.tasks)} method; {dataset_cls.name} has "
            f"{', '.join(dataset_cls.tasks or ())}: no task in common (`bench ls tasks` lists what each task needs)")


def fits(cell: Cell) -> str | None:
    """None when ``cell``'s method and dataset can run together (with its task, if it names one), else why not."""
    load_plugins()
    try:
        resolve_task(methods.get(cell.method), cell.task, datasets.get(cell.dataset))
    except ConfigError as exc:
        return str(exc)
    return None


def _predict(method: Method, episodes: Sequence[Episode], progress) -> list[Prediction]:
    if progress is None:
        preds = method.predict(episodes)
    else:
        bar = progress.add_task(f"{method.name}: predict", total=len(episodes))
        preds = []
        for ep in episodes:
            preds.extend(method.predict([ep]))
            progress.advance(bar)
    if len(preds) != len(episodes):
        raise MethodError(f"method {method.name!r} returned {len(preds)} predictions for {len(episodes)} episodes")
    for ep, p in zip(episodes, preds):
        if p.episode_id != ep.id:
            raise MethodError(f"method {method.name!r} returned predictions out of order: "
                              f"expected {ep.id!r}, got {p.episode_id!r}")
    return preds


@dataclass(frozen=True, slots=True)
class _Plan:
    """Everything a cell needs before any method code runs."""

    key: CellKey
    stem: str
    task: str
    impl: object
    method_cls: type[Method]
    dataset: object
    folds: list
    config: object
    pretrain: list | None = None  # raw episodes of the pre-training dataset, or None
    zoo: ZooEntry | None = None   # --preset zoo: the checkpoint the cell loads instead of training


def _pretrain_plan(spec: str, test_dataset: str) -> tuple[list[Episode], PretrainKey]:
    """The episodes and key entry of ``--pretrain-on DATASET[:SPLIT]``.

    Without a split every episode of the dataset is used; with one, the training side of that split (which
    must have a single fold: a model pre-trains once).
    """
    name, _, split = spec.partition(":")
    if not name:
        raise ConfigError(f"--pretrain-on expects DATASET or DATASET:SPLIT, got {spec!r}")
    if name == test_dataset:
        raise ConfigError(f"--pretrain-on {name}: the cell already tests on {name}; its own training folds are "
                          f"used without pre-training")
    ds = datasets.get(name)()
    if split:
        folds = ds.folds(ds.resolve_split(split, split))
        if len(folds) != 1:
            raise ConfigError(f"--pretrain-on {spec}: split {split!r} has {len(folds)} folds; pre-training needs a "
                              f"split with one training side (or none: every episode)")
        episodes = list(folds[0][0])
    else:
        episodes = ds.episodes()
    if not episodes:
        raise ConfigError(f"--pretrain-on {spec}: no training episodes")
    return episodes, PretrainKey(name, ds.revision, split or "all episodes", bool(ds.synthetic))


def preset_config(method_cls: type[Method], preset: str | None):
    """The method's default config (None), or a named preset such as ``full`` (the paper's sizes)."""
    if preset is None:
        return None
    known = presets(method_cls)
    if preset not in known:
        raise ConfigError(f"method {method_cls.name!r} has no config preset {preset!r}{did_you_mean(preset, known)} "
                          f"(presets: {', '.join(known) or 'none'})")
    return getattr(method_cls.Config, preset)()


def presets(method_cls: type[Method]) -> list[str]:
    """The config presets of a method: the public classmethods its Config class itself defines."""
    cfg = method_cls.Config
    return sorted(name for klass in getattr(cfg, "__mro__", (cfg,)) if klass is not object
                  for name, value in vars(klass).items() if isinstance(value, classmethod) and not name.startswith("_"))


def _plan(method: str, dataset: str, task: str | None, split: str | None, seed: int, limit: int | None,
          data_root: str | Path | None, preset: str | None = None, pretrain: str | None = None) -> _Plan:
    load_plugins()                       # a plugin's method or dataset is looked up like a built-in
    method_cls = methods.get(method)
    config = preset_config(method_cls, preset)
    dataset_cls = datasets.get(dataset)
    task_name = resolve_task(method_cls, task, dataset_cls)
    spec = get_task(task_name)
    impl = task_impl(task_name)
    ds = dataset_cls(root=data_root)
    split_name = ds.resolve_split(split, spec.default_split)
    folds = ds.folds(split_name)
    if limit is not None:
        if limit < 1:
            raise ConfigError(f"--limit must be at least 1, got {limit}")
        folds = [(train, test[:limit]) for train, test in folds]
    folds = [(train, test) for train, test in folds if test]
    if not folds:
        raise ConfigError(f"split {split_name!r} of dataset {dataset!r} has no test episodes")
    pre_eps, entry = None, None
    if pretrain is not None:
        pre_eps, entry = _pretrain_plan(pretrain, dataset)   # --data-root is the tested set's
        if any(train for train, _ in folds) and not method_cls.fine_tunes:
            raise ConfigError(f"method {method_cls.name!r} cannot fine-tune: pre-training on {entry.dataset} "
                              f"would be discarded by the training folds of split {split_name!r}; pick a split "
                              f"with no training side or a method that fine-tunes")
    zoo_entry = None
    if preset == ZOO_PRESET:
        zoo_cls = methods.get(method_cls.zoo_method(config))
        zoo_entry = _zoo_entry(zoo_cls, ds, split_name, folds, entry, seed)
        if zoo_cls is method_cls:                # the checkpoint's own config (a wrapper keeps its preset's)
            from bench.run.zoo import config_of

            config = config_of(method_cls, zoo_entry)
    key = CellKey(task=task_name, dataset=dataset, dataset_revision=ds.revision, split=split_name,
                  method=method_cls.name, method_version=method_cls.version,
                  config_hash=config_hash(method_cls(config, seed=seed)), seed=seed,
                  protocol_hash=impl.protocol_hash(), inputs_hash=impl.inputs_hash(), limit=limit,
                  preset=preset or None,   # only presets change the key: default configs keep theirs
                  pretrain=entry, checkpoint=zoo_entry.sha256 if zoo_entry is not None else None)
    stem = cell_stem(task_name, dataset, split_name, method_cls.name, seed, preset=preset, limit=limit,
                     pretrain=pretrain)
    return _Plan(key, stem, task_name, impl, method_cls, ds, folds, config, pre_eps, zoo_entry)


def _zoo_entry(method_cls: type[Method], ds, split: str, folds: list, pretrain: PretrainKey | None,
               seed: int) -> ZooEntry:
    """The zoo checkpoint a ``--preset zoo`` cell loads: trained on the ``--pretrain-on`` set, else on the
    training side of the cell's own (single-fold) split."""
    from bench.run.zoo import find

    if pretrain is not None:
        return find(method_cls, pretrain.dataset, pretrain.dataset_revision, pretrain.split, seed)
    if len(folds) != 1 or not folds[0][0]:
        raise ConfigError(f"--preset zoo: split {split!r} of {ds.name} has {len(folds)} fold(s)"
                          f"{' and no training side' if len(folds) == 1 else ''}; a zoo checkpoint serves a "
                          f"single-fold split it was trained on, or another dataset through --pretrain-on "
                          f"DATASET:SPLIT")
    return find(method_cls, ds.name, ds.revision, split, seed)


def planned(cell: Cell, data_root: str | Path | None = None) -> tuple[str, CellKey, Path, bool]:
    """What ``cell`` would be, without running any method code: its record stem and key, the folder its dataset
    is read from and whether that set is simulated (the Ray driver plans every cell before submitting)."""
    plan = _plan(cell.method, cell.dataset, cell.task, cell.split, cell.seed, cell.limit, data_root, cell.preset,
                 cell.pretrain)
    if cell.stream is not None:
        stem, key = _stream_key(plan, cell.stream)
        return stem, key, Path(plan.dataset.root), bool(plan.dataset.synthetic)
    return plan.stem, plan.key, Path(plan.dataset.root), bool(plan.dataset.synthetic)


def _stream_key(plan: _Plan, stream: str) -> tuple[str, CellKey]:
    """The record stem and key of the streaming cell of ``plan`` (bench.run.streaming)."""
    from bench.tasks.streaming import LatencyModel

    model = LatencyModel.parse(stream)
    if plan.impl.streaming is None:
        raise ConfigError(f"--stream: the {plan.task} task is not streamed (keypoints2d and fusion stream their "
                          "stored predictions, tracking re-runs its methods; actions are scored early instead: "
                          "bench early)")
    return plan.stem + stream_suffix(model.label), replace(plan.key, stream=model.label)


def run_cell(method: str, dataset: str, *, task: str | None = None, split: str | None = None, seed: int = 0,
             limit: int | None = None, store: Store | str | Path | None = None, force: bool = False,
             data_root: str | Path | None = None, progress: bool = False, preset: str | None = None,
             pretrain: str | None = None, latency: LatencyProtocol = LatencyProtocol(),
             stream: str | None = None) -> CellResult:
    """Run one cell and store its record atomically; skip it when the store has a record with the same key.

    ``stream`` (a latency model, :mod:`bench.run.streaming`) makes it the streaming cell: the offline cell is run
    (or found in the store), then streamed at that model's per-step time and scored; its own record is stored.

    ``pretrain`` ("DATASET" or "DATASET:SPLIT") makes every fold's model learn from that dataset first
    (:meth:`Method.pretrain`), in the tested dataset's joint layout where the task can retarget it; the
    record's key names it. A lock per cell makes a second process that asks for the same cell wait, then find
    the record and skip.
    """
    t_start = time.perf_counter()
    store = store if isinstance(store, Store) else Store(store)
    plan = _plan(method, dataset, task, split, seed, limit, data_root, preset, pretrain)
    if stream is not None:
        return _run_stream(plan, stream, store, force, data_root, progress, latency, t_start)
    if not force and store.matches(plan.stem, plan.key):   # stored already: no lock needed (a read-only store works)
        return CellResult(store.get(plan.stem), store.record_path(plan.stem), skipped=True)  # type: ignore[arg-type]
    with store.lock(plan.stem):
        if not force and store.matches(plan.stem, plan.key):
            return CellResult(store.get(plan.stem), store.record_path(plan.stem), skipped=True)  # type: ignore[arg-type]
        return _execute(plan, store, seed, progress, latency, t_start)


def _run_stream(plan: _Plan, stream: str, store: Store, force: bool, data_root: str | Path | None, progress: bool,
                latency: LatencyProtocol, t_start: float) -> CellResult:
    from bench.run.streaming import stream_record
    from bench.tasks.streaming import LatencyModel

    stem, key = _stream_key(plan, stream)
    if not force and store.matches(stem, key):
        return CellResult(store.get(stem), store.record_path(stem), skipped=True)  # type: ignore[arg-type]
    with store.lock(plan.stem):                  # the offline cell: reused when stored (never forced again)
        offline = (CellResult(store.get(plan.stem), store.record_path(plan.stem), skipped=True)  # type: ignore[arg-type]
                   if store.matches(plan.stem, plan.key) else _execute(plan, store, plan.key.seed, progress, latency,
                                                                      time.perf_counter()))
    with store.lock(stem):
        if not force and store.matches(stem, key):
            return CellResult(store.get(stem), store.record_path(stem), skipped=True)  # type: ignore[arg-type]
        record, path = stream_record(streamer(offline.record, store, data_root=data_root), plan.stem, stem,
                                     LatencyModel.parse(stream), store, t_start=t_start)
    return CellResult(record, path, skipped=False)


def _fold_model(plan: _Plan, pre: list[Episode] | None, train: Sequence[Episode], seed: int,
                stage: Callable[[str], None] = lambda what: None) -> Method:
    """One fold's model as a cell makes it: the zoo checkpoint loaded, else pre-trained on ``pre`` where there is
    one and fitted on the fold's training side; ``stage`` hears what it is doing."""
    model = plan.method_cls(plan.config, seed=seed)
    if plan.zoo is not None:                 # a published checkpoint: no training at all
        stage(f"loading {plan.zoo.checkpoint.name}")
        model.load_zoo(plan.zoo.checkpoint)
    elif pre is not None:
        stage(f"pre-training on {len(plan.pretrain)} episodes of {plan.key.pretrain.dataset}")
        model.pretrain(pre, plan.task)
    if train and plan.zoo is None:
        stage(f"training on {len(train)} episodes")
        model.fit(plan.impl.prepare(train, seed), plan.task)
    return model


def _execute(plan: _Plan, store: Store, seed: int, progress: bool, latency: LatencyProtocol,
             t_start: float) -> CellResult:
    impl, method_cls = plan.impl, plan.method_cls
    test_eps: list[Episode] = []
    preds: list[Prediction] = []
    fits: list[dict[str, object]] = []
    pre = None if plan.zoo is not None else _prepared_pretrain(plan, seed)
    n_folds = len(plan.folds)
    with progress_bar(progress) as bar:
        folds = bar.add_task(f"{method_cls.name}: {n_folds} fold(s)", total=n_folds) if bar is not None else None

        def stage(k: int, what: str) -> None:      # what the cell is doing now, with the elapsed time beside it
            if bar is not None:
                bar.update(folds, description=f"{method_cls.name}, fold {k}/{n_folds}: {what}")

        for k, (train, test) in enumerate(plan.folds, start=1):
            # one model per fold: cross-validation never lets a model see its test subject
            with fit_log() as log:
                model = _fold_model(plan, pre, train, seed, lambda what: stage(k, what))
            fits.append(fold_fits(plan.zoo is not None, (bool(train) or pre is not None) and model.learns(), log))
            stage(k, f"predicting {len(test)} episodes")
            fold_eps = impl.prepare(test, seed)
            preds.extend(_predict(model, fold_eps, bar))
            test_eps.extend(fold_eps)
            if bar is not None:
                bar.advance(folds)
    metrics = impl.score(test_eps, preds, RESAMPLE_SEED)
    extras = impl.extras(test_eps, preds)

    lat = None  # latency and complexity are those of the last fold's model
    step = model.latency_step(test_eps[0])
    if step is not None:
        lat = measure_latency(step, warmup=latency.warmup, iterations=latency.iterations, threads=latency.threads,
                              what=f"{method_cls.name}: one real-time step, batch 1")
    # params/FLOPs of the model that ran, and of the paper's full network at its input (beside its claims)
    complexity: dict[str, float] = {}
    for tm, paper in ((model.torch_model(), False), (model.paper_model(), True)):
        if tm is None:
            continue
        from bench.metrics.complexity import complexity as measure  # torch only when a method has a model

        module, input_shape = tm
        tag = f"_paper_config@{input_shape[-2]}x{input_shape[-1]}" if paper else ""
        complexity.update({f"{k}{tag}": float(v) for k, v in measure(module, input_shape).items()})

    pred_ref = store.write_predictions(plan.stem, preds)
    record = RunRecord(
        schema_version=SCHEMA_VERSION, key=plan.key, metrics=tuple(metrics), latency=lat, complexity=complexity,
        provenance={**_provenance(plan, time.perf_counter() - t_start), "fits": fits}, predictions=pred_ref,
        config=model.config_dict(),
        synthetic=plan.dataset.synthetic, n_episodes=sum(len(test) for _, test in plan.folds), extras=extras,
    )
    path = store.write_record(plan.stem, record)
    return CellResult(record, path, skipped=False)


def fold_fits(zoo: bool, fitted: bool, log: list[dict[str, object]]) -> dict[str, object]:
    """What one fold's model was: ``how`` is "zoo" (a published checkpoint), "loaded" (every fit read from the
    checkpoint cache), "trained" (every fit made in this run), "mixed", "fitted" (fitted in the run with nothing
    to cache: its fit is a table of the training data, e.g. k-NN or majority, or a few statistics, e.g. the angle
    filter's noise) or "none" (nothing to fit: filters, pretrained references, no training side); ``files``
    are the cache's checkpoints the fold read or wrote (what ``bench checkpoints pack`` gathers).

    >>> fold_fits(False, True, [{"file": "a.pt", "how": "loaded", "sha256": "0", "bytes": 1}])["how"]
    'loaded'
    >>> [fold_fits(True, False, [])["how"], fold_fits(False, True, [])["how"], fold_fits(False, False, [])["how"]]
    ['zoo', 'fitted', 'none']
    """
    hows = {str(e["how"]) for e in log}
    how = ("zoo" if zoo else "mixed" if len(hows) > 1 else hows.pop() if hows else "fitted" if fitted else "none")
    return {"how": how, "files": [dict(e) for e in log]}


def _provenance(plan: _Plan, wall_s: float) -> dict[str, object]:
    """The machine and code that ran the cell, and for a zoo cell the checkpoint and its card."""
    out = collect(wall_s)
    if plan.zoo is not None:
        from bench.core.paths import REPO_ROOT

        path = plan.zoo.checkpoint
        name = str(path.relative_to(REPO_ROOT)) if path.is_relative_to(REPO_ROOT) else str(path)
        out["checkpoint"] = {"file": name, "sha256": plan.zoo.sha256, "card": dict(plan.zoo.card)}
    return out


def _prepared_pretrain(plan: _Plan, seed: int) -> list[Episode] | None:
    """The pre-training episodes as the task prepares them, in the tested episodes' joint layout."""
    if plan.pretrain is None:
        return None
    target = next(ep for _, test in plan.folds for ep in test).skeleton
    episodes = plan.pretrain
    if any(ep.skeleton.name != target.name for ep in episodes):
        episodes = plan.impl.adapt_layout(episodes, target)
    return plan.impl.prepare(episodes, seed)


def _record_plan(record: RunRecord, data_root: str | Path | None, where: str) -> _Plan:
    """The plan of a stored run; the dataset must be at the run's revision."""
    k = record.key
    plan = _plan(k.method, k.dataset, k.task, k.split, k.seed, k.limit, data_root, k.preset,
                 k.pretrain.spec if k.pretrain else None)
    if plan.key.dataset_revision != k.dataset_revision:
        raise ConfigError(f"{where}dataset {k.dataset} is at revision {plan.key.dataset_revision}, the run "
                          f"was made on {k.dataset_revision}; re-run the cell instead")
    return plan


def _replan(record: RunRecord, data_root: str | Path | None, where: str) -> tuple[_Plan, list[Episode]]:
    """The plan and prepared test episodes of a stored run; the dataset must be at the run's revision."""
    plan = _record_plan(record, data_root, where)
    return plan, [ep for _, test in plan.folds for ep in plan.impl.prepare(test, record.key.seed)]


def prepared_episodes(record: RunRecord, *, data_root: str | Path | None = None) -> list[Episode]:
    """The episodes a stored run predicted, rebuilt from its dataset and task (no method code runs)."""
    return _replan(record, data_root, "")[1]


def rerun_folds(record: RunRecord, *, data_root: str | Path | None = None
                ) -> list[tuple[list[Episode], list[Episode], Method]]:
    """A stored run's method as the cell made it, fold by fold: ``(training episodes, prepared test episodes,
    model)``, each fold's model trained on its training side again (or the zoo checkpoint loaded)."""
    import json

    k = record.key
    plan = _record_plan(record, data_root, "")
    probe = plan.method_cls(plan.config, seed=k.seed)
    if json.loads(json.dumps(probe.config_dict())) != json.loads(json.dumps(record.config)):
        raise ConfigError(f"{k.method} on {k.dataset}: the method's config changed since this run; re-run the "
                          "cell first")
    pre = None if plan.zoo is not None else _prepared_pretrain(plan, k.seed)
    out = []
    for train, test in plan.folds:
        model = _fold_model(plan, pre, train, k.seed)
        out.append((list(train), plan.impl.prepare(test, k.seed), model))
    return out


def rerunner(record: RunRecord, *, data_root: str | Path | None = None
             ) -> tuple[list[Episode], Callable[[Sequence[Episode]], list[Prediction]]]:
    """The test episodes of a stored run, and its method as the cell made it (:func:`rerun_folds`) as a predict
    function: what a streaming re-run of a stateful method calls on sub-episodes
    (:func:`bench.tasks.streaming.frame_subset`, same ids)."""
    models: dict[str, Method] = {}
    episodes: list[Episode] = []
    for _, fold_eps, model in rerun_folds(record, data_root=data_root):
        models.update((ep.id, model) for ep in fold_eps)
        episodes.extend(fold_eps)

    def predict(eps: Sequence[Episode]) -> list[Prediction]:
        return [p for ep in eps for p in models[ep.id].predict([ep])]

    return episodes, predict


def streamer(record: RunRecord, store: Store, *, data_root: str | Path | None = None):
    """A :class:`bench.run.streaming.Streamer` of the stored run ``record``: its prepared episodes, and for a
    stateful task its method rebuilt (:func:`rerunner`)."""
    from bench.run.streaming import Streamer

    if task_impl(record.key.task).streaming == "rerun":
        episodes, predict = rerunner(record, data_root=data_root)
        return Streamer(record, store, episodes, predict)
    return Streamer(record, store, prepared_episodes(record, data_root=data_root))


def rescore(record_path: Path, store: Store, *, data_root: str | Path | None = None) -> CellResult:
    """Score a stored run again under the current metric protocol from its stored predictions.

    No method code runs: the test episodes are rebuilt from the dataset (whose revision must match the
    record's) and the task's current ``score`` is applied to the predictions the record points at.
    """
    t_start = time.perf_counter()
    old = store.get(record_path.stem)
    if old is None:
        raise ConfigError(f"no record {record_path} in store {store.root}")
    k = old.key
    plan, episodes = _replan(old, data_root, f"{record_path}: ")
    stem = plan.stem
    if k.stream is not None:                 # a streaming cell: its stored streamed predictions, its own name
        episodes = [ep for ep in episodes if plan.impl.streamed(ep)]
        stem = _stream_key(plan, k.stream)[0]
    if plan.key.inputs_hash != k.inputs_hash:
        raise ConfigError(f"{record_path}: the task's inputs changed since this run (inputs hash "
                          f"{k.inputs_hash} -> {plan.key.inputs_hash}); re-run the cell instead")
    preds = store.load_predictions(old)
    if [p.episode_id for p in preds] != [e.id for e in episodes]:
        raise ConfigError(f"{record_path}: stored predictions are for other episodes than the task prepares")
    metrics = plan.impl.score(episodes, preds, RESAMPLE_SEED)
    extras = plan.impl.extras(episodes, preds)
    key = replace(k, protocol_hash=plan.key.protocol_hash)
    if tuple(metrics) == tuple(old.metrics) and key == k:
        return CellResult(old, record_path, skipped=True)  # nothing changed
    provenance = {**collect(time.perf_counter() - t_start), "rescored_from_protocol": k.protocol_hash,
                  "inference_provenance": dict(old.provenance)}
    if k.stream is not None:
        extras = {**extras, "streaming": (old.extras or {}).get("streaming")}
    record = replace(old, key=key, metrics=tuple(metrics), provenance=provenance, extras=extras)
    with store.lock(stem):
        path = store.write_record(stem, record)
    return CellResult(record, path, skipped=False)
