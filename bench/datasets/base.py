"""What every dataset adapter shares: the data root, revisions, split protocols, safe pickles, resampling."""

from __future__ import annotations

import hashlib
import io
import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from bench.core import safe_io
from bench.core.errors import ConfigError, DatasetError, did_you_mean
from bench.core.types import Episode
from bench.core.paths import REPO_ROOT

__all__ = ["read_text", "Dataset", "DatasetInfo", "Fold", "SplitProtocol", "single_split", "leave_one_group_out",
           "leave_one_subject_out", "random_fraction_split", "data_root", "file_revision", "safe_pickle_load",
           "resample_episode", "REPO_ROOT"]

SAMPLES = REPO_ROOT / "datasets" / "samples"


def data_root(name: str, root: str | os.PathLike[str] | None = None) -> Path:
    """Where dataset ``name`` lives: ``root`` if given, else ``$BENCH_DATA/<name>``, else the shipped sample."""
    if root is not None:
        path = Path(root)
    elif os.environ.get("BENCH_DATA"):
        path = Path(os.environ["BENCH_DATA"]) / name
    else:
        path = SAMPLES / name
    if not path.is_dir():
        raise DatasetError(f"dataset folder for {name!r} not found; pass --data-root DIR or set BENCH_DATA "
                           f"(see datasets/{name}/README.md)", path=path)
    return path


def file_revision(paths: Iterable[Path], base: Path) -> str:
    """A content hash of the files an adapter read (names relative to ``base`` and bytes), 12 hex digits."""
    h = hashlib.sha256()
    for p in sorted(paths):
        h.update(str(p.relative_to(base)).encode())
        h.update(b"\0")
        safe_io.update_hash(h, p)
    return h.hexdigest()[:12]


def read_text(path: Path) -> str:
    """A dataset's text file as str: a regular file within the text size limit, UTF-8 (errors name the file and
    line, see bench.core.safe_io)."""
    return safe_io.read_text(path)


class _RestrictedUnpickler(pickle.Unpickler):
    """Allows numpy arrays and plain containers only; anything else could run code on load.

    Constructors that can be told to allocate (``bytes(n)``, an array of a claimed shape) are checked against
    ``max_bytes`` (a few times the pickle's own size: a real array's data is in the file), so a tiny pickle
    cannot exhaust memory.
    """

    _ALLOWED = {
        ("numpy", "ndarray"), ("numpy", "dtype"), ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"), ("builtins", "dict"), ("builtins", "list"), ("builtins", "tuple"),
        ("builtins", "set"), ("builtins", "frozenset"), ("builtins", "str"), ("builtins", "bytes"),
        ("builtins", "int"), ("builtins", "float"), ("builtins", "complex"), ("builtins", "bool"),
        ("collections", "OrderedDict"), ("_codecs", "encode"),
    }

    def __init__(self, file, *, max_bytes: int, **kwargs):
        super().__init__(file, **kwargs)
        self.max_bytes = max_bytes

    def _check(self, n: int, what: str) -> None:
        if n > self.max_bytes:
            raise pickle.UnpicklingError(f"refused: {what} would allocate {n} bytes from a "
                                         f"{self.max_bytes // 4}-byte pickle")

    def find_class(self, module: str, name: str):  # noqa: D401 - pickle API
        if (module, name) not in self._ALLOWED:
            raise pickle.UnpicklingError(f"refused to load {module}.{name}")
        found = super().find_class(module, name)
        if (module, name) == ("builtins", "bytes"):
            def guarded_bytes(*args):
                if args and isinstance(args[0], int):
                    self._check(args[0], "bytes(n)")
                return bytes(*args)
            return guarded_bytes
        if name == "_reconstruct":
            def guarded_reconstruct(subtype, shape, dtype):
                dims = shape if isinstance(shape, tuple) else (shape,)
                if not all(isinstance(d, int) and d >= 0 for d in dims):
                    raise pickle.UnpicklingError(f"refused: array shape {shape!r}")
                itemsize = np.dtype(dtype).itemsize if not isinstance(dtype, bytes) else 1
                self._check(int(np.prod(dims, dtype=np.float64)) * max(itemsize, 1), "an array")
                return found(subtype, shape, dtype)
            return guarded_reconstruct
        return found


def safe_pickle_load(path: Path) -> object:
    """Load a data pickle with a restricted unpickler (numpy arrays and plain containers only): a regular file
    within the pickle size limit, whose loading cannot allocate much more than its own size."""
    data = safe_io.read_bytes(path, kind="pickle")
    try:
        return _RestrictedUnpickler(io.BytesIO(data), encoding="latin1",
                                    max_bytes=4 * len(data) + (1 << 20)).load()
    except pickle.UnpicklingError as exc:
        if str(exc).startswith("refused"):
            raise DatasetError(f"expected a data pickle of numpy arrays and plain containers: {exc}",
                               path=path) from None
        raise DatasetError(f"expected a readable pickle, it is truncated or corrupt ({exc})", path=path) from None
    except (Exception, MemoryError, RecursionError) as exc:  # only allowed types load: any failure is corruption
        raise DatasetError(f"expected a readable pickle, it is truncated or corrupt ({type(exc).__name__}: "
                           f"{str(exc)[:200]})", path=path) from None


Fold = tuple[list[Episode], list[Episode]]   # (train, test)


@dataclass(frozen=True, slots=True)
class SplitProtocol:
    """A split as data: one or more (train, test) folds. ``description`` says where it comes from.

    Cross-validation protocols (leave-one-subject-out) have a fold per held-out group; a run fits one model
    per fold and scores the pooled test predictions, so every episode is predicted by a model that never saw
    its subject.
    """

    name: str
    description: str
    folds: Callable[[Sequence[Episode]], list[Fold]]   # episodes -> [(train, test), ...]


def single_split(name: str, description: str,
                 assign: Callable[[Sequence[Episode]], Fold]) -> SplitProtocol:
    """A protocol with one (train, test) fold."""
    return SplitProtocol(name, description, lambda eps: [assign(eps)])


def leave_one_group_out(name: str, description: str, key: Callable[[Episode], str]) -> SplitProtocol:
    """One fold per distinct ``key(episode)`` (e.g. the subject), that group held out for testing."""

    def folds(eps: Sequence[Episode]) -> list[Fold]:
        groups = sorted({key(e) for e in eps})
        return [([e for e in eps if key(e) != g], [e for e in eps if key(e) == g]) for g in groups]

    return SplitProtocol(name, description, folds)


def leave_one_subject_out() -> SplitProtocol:
    return leave_one_group_out("loso", "leave-one-subject-out: one fold per subject", lambda e: e.subject)


def random_fraction_split(name: str, description: str, test_fraction: float, seed: int = 0,
                          stratify: str | None = None) -> SplitProtocol:
    """A seeded random split (e.g. paper 003's 75/25), stratified by a label when ``stratify`` names one."""
    if not 0 < test_fraction < 1:
        raise ConfigError(f"test_fraction must be in (0, 1), got {test_fraction}")

    def assign(eps: Sequence[Episode]) -> Fold:
        import hashlib

        groups: dict[str, list[Episode]] = {}
        for e in eps:
            groups.setdefault(e.labels.get(stratify, "") if stratify else "", []).append(e)
        test_ids: set[str] = set()
        for g in sorted(groups):
            members = sorted(groups[g], key=lambda e: e.id)
            digest = hashlib.sha256(f"{seed}\0{name}\0{g}".encode()).digest()
            order = np.random.default_rng(int.from_bytes(digest[:8], "little")).permutation(len(members))
            k = int(round(test_fraction * len(members)))
            test_ids.update(members[i].id for i in order[:k])
        return [e for e in eps if e.id not in test_ids], [e for e in eps if e.id in test_ids]

    return single_split(name, description, assign)


@dataclass(frozen=True, slots=True)
class DatasetInfo:
    """What ``bench data info`` prints."""

    name: str
    root: str
    revision: str
    episodes: int
    subjects: tuple[str, ...]
    classes: tuple[str, ...]
    frames: int
    fps: tuple[float, ...]
    synthetic: bool
    splits: tuple[str, ...]


class Dataset:
    """Base class of adapters. Subclasses set ``name`` and ``description`` and implement ``_load``.

    ``load()`` reads everything once and caches the episodes; ``revision`` is the content hash of what it read.
    """

    name: str = ""
    description: str = ""
    synthetic: bool = False
    default_split: str | None = None   # used when the task's default split is not one of this dataset's
    tasks: tuple[str, ...] | None = None   # the tasks its data serves; None: it depends on the files (e.g. MCAP)

    def __init__(self, root: str | os.PathLike[str] | None = None):
        self.root = data_root(self.name, root)
        # a folder written by the simulator says so, whichever adapter reads it
        self.synthetic = type(self).synthetic or (self.root / "SYNTHETIC.json").is_file()
        self._episodes: list[Episode] | None = None
        self._files: list[Path] = []

    # -- subclass API -------------------------------------------------------------------------------------------
    def _load(self) -> list[Episode]:
        raise NotImplementedError

    def split_protocols(self) -> Mapping[str, SplitProtocol]:
        return {"all": single_split("all", "every episode is a test episode (no training)",
                                    lambda eps: ([], list(eps)))}

    # -- public API ---------------------------------------------------------------------------------------------
    def _read(self, path: Path) -> Path:
        """Record that ``path`` is part of the revision (adapters call it for every file they read)."""
        self._files.append(path)
        return path

    def episodes(self) -> list[Episode]:
        if self._episodes is None:
            self._files = []
            eps = self._load()
            if not eps:
                raise DatasetError(f"no {self.name} episodes found; expected the layout in datasets/{self.name}/README.md",
                                   path=self.root)
            self._episodes = self._attach_truth(eps)
        return self._episodes

    def _attach_truth(self, eps: list[Episode]) -> list[Episode]:
        """Simulated datasets ship the clean truth beside the native files (``truth/<episode id>.npz``, see
        bench.sim.synth); attach it as ``joints3d_true`` and ``angles``."""
        folder = self.root / "truth"
        if not folder.is_dir():
            return eps
        from dataclasses import replace

        out = []
        for ep in eps:
            path = folder / f"{ep.id}.npz"
            if not path.is_file():
                out.append(ep)
                continue
            z = safe_io.load_npz(self._read(path))
            if "joints3d" not in z or "angles" not in z:
                raise DatasetError(f"expected an npz with joints3d and angles, found {sorted(z)}", path=path)
            joints, angles = z["joints3d"], z["angles"]
            if ep.joints3d is not None and joints.shape != ep.joints3d.shape:
                raise DatasetError(f"truth joints3d {joints.shape} do not match the episode's {ep.joints3d.shape}",
                                   path=path)
            out.append(replace(ep, angles=angles, joints3d_true=joints))
        return out

    @property
    def revision(self) -> str:
        self.episodes()
        return file_revision(set(self._files), self.root)

    def resolve_split(self, preferred: str | None, task_default: str) -> str:
        """``preferred`` if given, else the task's default if this dataset has it, else the dataset's own."""
        protocols = self.split_protocols()
        if preferred is not None:
            return preferred
        if task_default in protocols:
            return task_default
        if self.default_split is not None:
            return self.default_split
        if len(protocols) == 1:
            return next(iter(protocols))
        raise ConfigError(f"dataset {self.name!r} has no {task_default!r} split; choose one with --split "
                          f"({', '.join(protocols)})")

    def folds(self, name: str) -> list[Fold]:
        """The (train, test) folds of split protocol ``name``."""
        protocols = self.split_protocols()
        if name not in protocols:
            raise ConfigError(f"dataset {self.name!r} has no split {name!r}{did_you_mean(name, protocols)} (splits: "
                              f"{', '.join(protocols)})")
        return protocols[name].folds(self.episodes())

    def split(self, name: str) -> Fold:
        """The single (train, test) pair of a one-fold protocol."""
        folds = self.folds(name)
        if len(folds) != 1:
            raise ConfigError(f"split {name!r} of {self.name!r} has {len(folds)} folds; use folds()")
        return folds[0]

    def info(self) -> DatasetInfo:
        eps = self.episodes()
        classes = sorted({v for e in eps for k, v in e.labels.items() if k in ("action", "class", "genre")})
        return DatasetInfo(
            name=self.name, root=str(self.root), revision=self.revision, episodes=len(eps),
            subjects=tuple(sorted({e.subject for e in eps if e.subject})), classes=tuple(classes),
            frames=sum(e.num_frames for e in eps), fps=tuple(sorted({e.fps for e in eps})),
            synthetic=self.synthetic, splits=tuple(self.split_protocols()),
        )


def _interp_rows(t_out: np.ndarray, t_src: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``values (T, ...)`` along axis 0; NaN samples are skipped per channel."""
    flat = values.reshape(values.shape[0], -1)
    out = np.full((t_out.shape[0], flat.shape[1]), np.nan)
    for c in range(flat.shape[1]):
        ok = np.isfinite(flat[:, c])
        if ok.sum() >= 2:
            out[:, c] = np.interp(t_out, t_src[ok], flat[ok, c])
        elif ok.sum() == 1:
            out[:, c] = flat[ok, c][0]
    return out.reshape(t_out.shape[0], *values.shape[1:])


def resample_episode(ep: Episode, fps: float) -> Episode:
    """Linearly interpolate the per-frame 3D joints, confidences and streams to ``fps``.

    As D-LSAM's loader does with ``interp1d``: output frames at ``k / fps`` from 0 to the last input time.
    Streams are resampled on their own timestamps onto the same output grid, keeping their delay.
    """
    from dataclasses import replace

    if ep.joints3d is None:
        raise ConfigError(f"episode {ep.id!r} has no 3D joints to resample")
    if fps <= 0:
        raise ConfigError(f"fps must be positive, got {fps}")
    if abs(ep.fps - fps) < 1e-9:
        return ep
    t_src = np.arange(ep.num_frames) / ep.fps
    n_out = int(np.floor(t_src[-1] * fps + 1e-9)) + 1
    t_out = np.arange(n_out) / fps
    joints = _interp_rows(t_out, t_src, ep.joints3d)                           # (T', J, 3)
    conf = None if ep.confidence is None else _interp_rows(t_out, t_src, ep.confidence)
    streams = tuple(replace(s, joints=_interp_rows(t_out, s.timestamps, s.joints), timestamps=t_out)
                    for s in ep.streams)
    return replace(ep, fps=float(fps), joints3d=joints, confidence=conf, streams=streams,
                   meta={**ep.meta, "resampled_from_fps": ep.fps})
