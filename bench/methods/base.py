"""The Method contract. Methods are plain classes: they work without the registry, which only names them."""

from __future__ import annotations

import json
from dataclasses import asdict, fields, is_dataclass
from pathlib import Path
from typing import Any, Callable, ClassVar, Mapping, Sequence

from bench.core.errors import ConfigError
from bench.core.hashing import stable_hash
from bench.core.types import Episode, Prediction

__all__ = ["Method", "Training", "config_from_dict", "config_hash"]


class Training:
    """One model's training as a sequence of optimiser steps, so ``bench train`` can save it part way and resume
    it after an interruption (:mod:`bench.run.train`); a method's ``fit`` runs the same object to the end, so a
    trained zoo checkpoint is the model ``fit`` would have made with that config and seed.

    - ``total_steps`` / ``done``: the steps of the whole run and the steps taken so far.
    - ``step()`` takes one optimiser step and returns its loss; ``lr()`` the learning rate it used.
    - ``state()`` is everything needed to continue (weights, optimiser, random generators, sampling order) as a
      blob ``torch.load(weights_only=True)`` reads; ``restore(state)`` continues from it, so an interrupted and
      resumed run takes the same steps as an uninterrupted one.
    - ``finish()`` runs what follows the optimiser steps (a second, short stage where a method has one) and
      installs the trained model in the method, ready for ``predict`` and ``checkpoint_bytes``.
    - ``context()`` is the torch setting every step runs under (deterministic kernels, fixed thread count).
    """

    total_steps: int = 0
    done: int = 0

    def step(self) -> float:
        raise NotImplementedError

    def lr(self) -> float:
        raise NotImplementedError

    def state(self) -> dict[str, Any]:
        raise NotImplementedError

    def restore(self, state: Mapping[str, Any]) -> None:
        raise NotImplementedError

    def finish(self) -> None:
        raise NotImplementedError

    def context(self) -> Any:
        raise NotImplementedError


class Method:
    """Base class. Subclasses set ``name``, ``version``, ``tasks`` and a ``Config`` dataclass.

    - ``fit(train, task)`` learns from training episodes (a no-op for filters).
    - ``pretrain(episodes, task)`` learns from another dataset first (``bench run --pretrain-on``); by default
      it is ``fit``. Methods whose ``fit`` then continues from the pre-trained weights (fine-tuning) set
      ``fine_tunes = True``; for the others a cell may pre-train only where the tested split has no training
      side (train on one dataset, test on another).
    - ``predict(episodes)`` returns one :class:`Prediction` per episode, in order.
    - ``latency_step(episode)`` returns a zero-argument callable doing one real-time update at batch 1, so the
      runner can time it; ``None`` where the method has no on-line step.
    - ``torch_model()`` returns ``(module, input_shape)`` for params/FLOPs, or ``None``; ``paper_model()`` the
      same for the paper's full config (measured into the record as ``params_paper_config@HxW`` / ``flops_...``).
    - ``batch_tolerance``: what ``predict`` promises about one episode's result when other episodes share the
      call. ``0.0``: the same bits as ``predict([episode])`` (on the same machine and thread count); else the
      relative tolerance within which they agree, where batched kernels round differently (checked for every
      registered method by tests/test_batch_invariance.py).
    - ``exact_numerics``: True where the method computes in float64 with no iterative optimiser, so on
      another CPU its metrics move only by rounding; False for methods trained by an iterative optimiser (SGD,
      EM, k-means, dictionary learning) or running float32 networks, whose metrics on another CPU move within
      training noise. It chooses the tolerance of ``bench compare --check`` (bench.report.compare.tolerance).
    - ``seeded``: True where the seed changes what the method outputs (random initialisation, sampled training
      data or noise). Published tables report such methods over several training seeds (``bench grid --suite
      full --seeds 0,1,2``); a method with ``seeded`` False runs once (seed 0), since every seed gives the same
      predictions (tests/test_seeds.py checks both ways on a small set).
    Bump ``version`` whenever a change alters what the method outputs: it is part of the store's cell key.
    """

    name: ClassVar[str] = ""
    version: ClassVar[str] = "1"
    tasks: ClassVar[tuple[str, ...]] = ()
    Config: ClassVar[type] = type(None)
    fine_tunes: ClassVar[bool] = False
    batch_tolerance: ClassVar[float] = 0.0
    exact_numerics: ClassVar[bool] = True
    seeded: ClassVar[bool] = False

    @classmethod
    def reads_ground_truth(cls, config: Mapping[str, object]) -> bool:
        """Whether a run with this (resolved) config feeds the method ground truth, e.g. oracle poses; the
        leaderboard marks such rows. False unless a method says otherwise."""
        return False

    def __init__(self, config: Any = None, *, seed: int = 0):
        if config is None:
            config = self.Config() if self.Config is not type(None) else None
        self.config = config
        self.seed = seed

    def fit(self, train: Sequence[Episode], task: str) -> None:
        """Learn from ``train``. Filters and references need nothing."""

    def learns(self) -> bool:
        """Whether ``fit`` learns anything (a method that keeps the base class's ``fit`` does not); what a
        record's per-fold ``fits`` says of a fold that neither trained nor loaded a checkpoint."""
        return type(self).fit is not Method.fit

    def pretrain(self, episodes: Sequence[Episode], task: str) -> None:
        """Learn from another dataset's episodes before ``fit`` (paper 001 pre-trains on AIST++)."""
        self.fit(episodes, task)

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        raise NotImplementedError

    def latency_step(self, episode: Episode) -> Callable[[], object] | None:
        return None

    def torch_model(self) -> tuple[Any, Any] | None:
        return None

    def paper_model(self) -> tuple[Any, Any] | None:
        """``(module, input_shape)`` of the paper's full config at the paper's input size, untrained, so a run
        record can store its params/FLOPs beside the paper's claims whatever config the run trained; or None."""
        return None

    def training(self, train: Sequence[Episode], task: str, device: str = "cpu") -> Training:
        """``fit``'s training as a resumable :class:`Training` (``bench train``); methods that learn by an
        optimiser override it, the others cannot be trained into the model zoo."""
        from bench.core.errors import MethodError

        raise MethodError(f"method {self.name!r} has no step-by-step training for the model zoo (methods that "
                          f"have one: see `bench ls baselines`)")

    @classmethod
    def zoo_method(cls, config: Any) -> str:
        """The method whose zoo checkpoint a ``--preset zoo`` cell of this method loads: its own, unless it wraps a
        learned method (the pose tracker's pose source)."""
        return cls.name

    def load_zoo(self, path: Path) -> None:
        """Load the zoo checkpoint of :meth:`zoo_method` (a ``--preset zoo`` cell, instead of any training)."""
        self.load(path)

    def save(self, path: Path) -> None:
        """Stateless methods have nothing to save beyond their config."""
        Path(path).write_text(json.dumps(self.config_dict(), sort_keys=True))

    def load(self, path: Path) -> None:
        from bench.core import safe_io
        from bench.core.errors import MethodError

        values = safe_io.read_json(path, error=safe_io.file_error(MethodError))
        if not isinstance(values, dict):
            raise MethodError(f"{path}: expected a JSON object of config values, found {type(values).__name__}")
        self.config = config_from_dict(self.Config, values)

    def config_dict(self) -> dict[str, Any]:
        return asdict(self.config) if is_dataclass(self.config) else {}


def config_from_dict(cls: type, values: dict[str, Any]) -> Any:
    """Build config dataclass ``cls`` from ``values``; unknown keys are errors, with the known ones listed."""
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"unknown config key(s) {', '.join(unknown)} for {cls.__name__}; "
                          f"expected some of {', '.join(sorted(known))}")
    return cls(**values)


def config_hash(method: Method) -> str:
    """12 hex digits identifying (method name, version, resolved config)."""
    return stable_hash({"name": method.name, "version": method.version, "config": method.config_dict()})
