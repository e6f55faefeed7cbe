"""Contract tests over every registered dataset adapter."""

import importlib

import pytest

from bench.datasets.base import Dataset
from bench.core.errors import DatasetError
from bench.datasets.registry import datasets
from tests.conftest import REPO, SAMPLES

NAMES = sorted(datasets)


@pytest.mark.parametrize("name", NAMES)
def test_adapter_contract(name):
    cls = datasets.get(name)
    assert issubclass(cls, Dataset) and cls.name == name and cls.description
    real = cls.__mro__[1] if name.endswith("-sim") else cls      # a simulated set uses the real adapter
    module = importlib.import_module(real.__module__)
    assert callable(getattr(module, "write", None)), f"{cls.__module__} needs a write(episodes, root) for the simulator"
    assert module.__doc__ and len(module.__doc__) > 200, "the module docstring documents the on-disk layout"
    card = REPO / "datasets" / ("synthetic" if name.endswith("-sim") else name) / "README.md"
    assert card.is_file(), f"dataset card datasets/{name}/README.md is missing"
    text = card.read_text().lower()
    for section in ("licence", "layout", "--data-root"):
        assert section in text or section.replace("licence", "license") in text, (name, section)


@pytest.mark.parametrize("name", NAMES)
def test_adapter_loads_its_shipped_sample_or_says_where_to_get_data(name, tmp_path, monkeypatch):
    cls = datasets.get(name)
    monkeypatch.delenv("BENCH_DATA", raising=False)
    if name.endswith("-sim"):
        assert cls.synthetic  # generated on first use; tests/datasets/test_synth.py covers the formats
    elif (SAMPLES / name).is_dir():
        ds = cls()
        info = ds.info()
        assert info.episodes > 0 and len(info.revision) == 12 and info.splits
        for split in info.splits:
            for train, test in ds.folds(split):
                assert not {e.id for e in train} & {e.id for e in test}
    else:
        with pytest.raises(DatasetError, match="--data-root"):
            cls()
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError):
        cls(tmp_path / "empty").episodes()
