"""The model zoo: `bench train` writes checkpoint, card and curve, resumes an interrupted run to the same model,
and `bench run --preset zoo` loads the checkpoint without training (a missing or altered one is an error)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("cv2")

from bench.cli import main  # noqa: E402
from bench.core.errors import ConfigError  # noqa: E402
from bench.run import train as training  # noqa: E402
from bench.run import zoo  # noqa: E402

STEPS = 6


@pytest.fixture(scope="module")
def dance_root(tmp_path_factory):
    """A small simulated dance set (two subjects, two classes): its random-80-20 split has a training side."""
    from bench.sim.synth import synth

    return synth("dance", tmp_path_factory.mktemp("zoo") / "dance", subjects=2, reps=1, seed=0,
                 classes=("spin", "jump"))


def _state(path):
    blob = torch.load(path, map_location="cpu", weights_only=True)
    return blob["state"], blob["losses"]


@pytest.fixture(scope="module")
def trained(dance_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("zoo_full")
    result = training.train("mc-hrnet-am", "dance", split="random-80-20", seed=1, steps=STEPS, zoo_dir=out,
                       data_root=dance_root)
    return out, result


def test_train_writes_checkpoint_card_and_curve(trained, dance_root):
    out, result = trained
    stem = "mc-hrnet-am__dance__zoo__seed1"
    card = json.loads((out / f"{stem}.card.json").read_text())
    assert result.entry.checkpoint == out / f"{stem}.pt" and result.resumed_at == 0 and result.steps_run == STEPS
    assert card["sha256"] == zoo.sha256_file(out / f"{stem}.pt") and card["size_bytes"] == (out / f"{stem}.pt").stat().st_size
    from bench.datasets.registry import datasets

    assert card["dataset_revision"] == datasets.get("dance")(root=dance_root).revision
    assert (card["method"], card["split"], card["split_side"], card["seed"], card["steps"], card["preset"]) == \
        ("mc-hrnet-am", "random-80-20", "train", 1, STEPS, "zoo")
    assert card["config"]["steps"] == STEPS and card["samples_seen"] == STEPS * card["batch_size"]
    rows = list(csv.DictReader(open(out / card["curve"])))
    assert [int(r["step"]) for r in rows] == list(range(1, STEPS + 1))
    _, losses = _state(out / f"{stem}.pt")
    assert [float(r["loss"]) for r in rows] == losses      # the curve is the checkpoint's own losses
    assert not (out / f"{stem}.resume.pt").exists()


def test_interrupted_run_resumes_to_the_same_model(trained, dance_root, tmp_path):
    out, _ = trained

    def stop_at_3(done, total, loss):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        training.train("mc-hrnet-am", "dance", split="random-80-20", seed=1, steps=STEPS, zoo_dir=tmp_path,
                  data_root=dance_root, on_step=stop_at_3)
    assert (tmp_path / "mc-hrnet-am__dance__zoo__seed1.resume.pt").exists()
    assert not (tmp_path / "mc-hrnet-am__dance__zoo__seed1.card.json").exists()   # nothing published half-way
    again = training.train("mc-hrnet-am", "dance", split="random-80-20", seed=1, steps=STEPS, zoo_dir=tmp_path,
                      data_root=dance_root)
    assert (again.resumed_at, again.steps_run) == (3, STEPS - 3)
    # same machine, one thread, deterministic kernels: the resumed run takes exactly the uninterrupted run's steps
    a, la = _state(out / "mc-hrnet-am__dance__zoo__seed1.pt")
    b, lb = _state(tmp_path / "mc-hrnet-am__dance__zoo__seed1.pt")
    assert la == lb and a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    rows = list(csv.DictReader(open(tmp_path / "mc-hrnet-am__dance__zoo__seed1.curve.csv")))
    assert [int(r["step"]) for r in rows] == list(range(1, STEPS + 1))
    # a saved run of other settings is refused, not silently continued
    with pytest.raises(KeyboardInterrupt):
        training.train("mc-hrnet-am", "dance", split="random-80-20", seed=1, steps=STEPS, zoo_dir=tmp_path,
                  data_root=dance_root, on_step=stop_at_3)
    with pytest.raises(ConfigError, match="other settings"):
        training.train("mc-hrnet-am", "dance", split="random-80-20", seed=1, steps=STEPS + 1, zoo_dir=tmp_path,
                  data_root=dance_root)


def test_train_is_fit(trained, dance_root):
    """`bench train` makes the model `fit` makes with the same config and seed (one training code path)."""
    from bench.datasets.registry import datasets
    from bench.methods.hrnet import MCHRNetAMMethod
    from bench.tasks import task_impl

    out, result = trained
    cfg = zoo.config_of(MCHRNetAMMethod, result.entry)
    m = MCHRNetAMMethod(cfg, seed=1)
    m.use_cache = False
    train, _ = datasets.get("dance")(root=dance_root).split("random-80-20")
    m.fit(task_impl("keypoints2d").prepare(train, 1), "keypoints2d")
    a, la = _state(result.entry.checkpoint)
    b = m._net.state_dict()
    assert la == m.losses and all(torch.equal(a[k], b[k]) for k in a)


def test_zoo_cell_loads_the_checkpoint(trained, dance_root, tmp_path, monkeypatch):
    from bench.run.runner import run_cell

    out, result = trained
    monkeypatch.setenv("BENCH_ZOO", str(out))
    res = run_cell("mc-hrnet-am", "dance", split="random-80-20", seed=1, preset="zoo", store=tmp_path / "store",
                   data_root=dance_root, limit=1)
    rec = res.record
    assert rec.key.preset == "zoo" and rec.key.checkpoint == result.entry.sha256
    assert json.loads(json.dumps(rec.config)) == result.entry.card["config"]
    assert rec.provenance["checkpoint"]["sha256"] == result.entry.sha256
    assert rec.provenance["checkpoint"]["card"]["steps"] == STEPS
    assert np.isfinite([m.value for m in rec.metrics if m.name == "oks_ap"]).all()
    stored = json.loads(res.path.read_text())
    assert stored["key"]["checkpoint"] == result.entry.sha256
    # the pose tracker's zoo preset tracks the poses of that checkpoint (its own config stays the tracker's)
    tr = run_cell("pose-tracker", "dance", split="random-80-20", seed=1, preset="zoo", store=tmp_path / "store",
                  data_root=dance_root, limit=1).record
    assert tr.key.checkpoint == result.entry.sha256 and tr.config["pose_source"] == "mc-hrnet-am"
    assert "mota" in {m.name for m in tr.metrics}


def test_missing_or_altered_checkpoint_is_one_error_line(trained, dance_root, tmp_path, monkeypatch, capsys):
    import shutil

    out, _ = trained
    argv = ["run", "mc-hrnet-am", "dance", "--split", "random-80-20", "--seed", "1", "--preset", "zoo",
            "--data-root", str(dance_root), "--store", str(tmp_path / "store"), "--limit", "1"]
    monkeypatch.setenv("BENCH_ZOO", str(tmp_path / "empty"))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: no zoo checkpoint for mc-hrnet-am on dance (seed 1)") and "bench train" in err
    assert len(err.splitlines()) == 1
    altered = tmp_path / "altered"
    shutil.copytree(out, altered)
    ckpt = altered / "mc-hrnet-am__dance__zoo__seed1.pt"
    data = bytearray(ckpt.read_bytes())
    data[len(data) // 2] ^= 0xFF
    ckpt.write_bytes(bytes(data))
    monkeypatch.setenv("BENCH_ZOO", str(altered))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "differs from its card" in err and len(err.splitlines()) == 1
    # a card for another seed does not serve this one
    assert main([*argv[:6], "2", *argv[7:]]) == 2
    assert "no zoo checkpoint" in capsys.readouterr().err


def test_cli_train_and_ls_baselines(dance_root, tmp_path, capsys, monkeypatch):
    out = tmp_path / "zoo"
    assert main(["train", "hrnet-w32", "dance", "--split", "random-80-20", "--steps", "2", "--out", str(out),
                 "--data-root", str(dance_root)]) == 0
    said = capsys.readouterr().out
    assert "trained hrnet-w32 on dance: 2 steps" in said and "sha256" in said
    assert (out / "hrnet-w32__dance__zoo__seed0.curve.png").stat().st_size > 1000
    monkeypatch.setenv("BENCH_ZOO", str(out))
    assert main(["ls", "baselines", "--json"]) == 0
    rows = {r["method"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["hrnet-w32"]["trains"] and rows["hrnet-w32"]["zoo"][0]["steps"] == 2
    assert not rows["hold-last"]["trains"] and rows["mc-hrnet-am"]["zoo"] == []
    # methods without step-wise training, and --device cuda without CUDA, say so in one line
    assert main(["train", "hold-last", "aistpp", "--out", str(out)]) == 2
    assert "hold-last" in capsys.readouterr().err
    if not torch.cuda.is_available():
        assert main(["train", "hrnet-w32", "dance", "--device", "cuda", "--out", str(out)]) == 2
        assert "no CUDA device" in capsys.readouterr().err


def test_default_training_split_has_a_training_side(dance_root):
    """keypoints2d's default split is 'test' (test-only on dance): with no --split, train takes the one
    single-fold split that has a training side."""
    from bench.datasets.registry import datasets

    ds = datasets.get("dance")(root=dance_root)
    assert "test" in ds.split_protocols() and not ds.folds("test")[0][0]
    assert training._training_split(ds, "test") == "random-80-20"


def test_grid_leaves_out_zoo_cells_without_a_checkpoint(trained, dance_root, monkeypatch):
    """A suite at --seeds 0,1,2 lists a zoo cell whose seed has no checkpoint as left out, with the command that
    would make it; the seed that has one runs."""
    from bench.run.grid import fitting
    from bench.run.runner import Cell

    out, _ = trained
    monkeypatch.setenv("BENCH_ZOO", str(out))
    monkeypatch.setenv("BENCH_DATA", str(dance_root.parent))
    cells = [Cell(method="mc-hrnet-am", dataset="dance", task="keypoints2d", split="random-80-20", seed=s,
                  preset="zoo") for s in (0, 1)]
    ok, left_out = fitting(cells)
    assert [c.seed for c in ok] == [1]
    assert [c.seed for c, _ in left_out] == [0] and "bench train mc-hrnet-am dance" in left_out[0][1]


def test_detr_cmac_resumes_to_the_same_model(dance_root, tmp_path):
    """The two-stage trainer (DETR steps, then the fusion in finish) resumes exactly too."""
    def stop_at_2(done, total, loss):
        if done == 2:
            raise KeyboardInterrupt

    kw = dict(split="random-80-20", seed=0, steps=4, data_root=dance_root)
    whole = training.train("detr-cmac", "dance", zoo_dir=tmp_path / "a", **kw)
    with pytest.raises(KeyboardInterrupt):
        training.train("detr-cmac", "dance", zoo_dir=tmp_path / "b", on_step=stop_at_2, **kw)
    resumed = training.train("detr-cmac", "dance", zoo_dir=tmp_path / "b", **kw)
    assert resumed.resumed_at == 2
    a = torch.load(whole.entry.checkpoint, weights_only=True)
    b = torch.load(resumed.entry.checkpoint, weights_only=True)
    assert a["losses"] == b["losses"] and a["fusion_losses"] == b["fusion_losses"]
    for part in ("detr", "fusion"):
        assert all(torch.equal(a[part][k], b[part][k]) for k in a[part])


def test_committed_zoo_is_whole():
    """Every published checkpoint matches its card (sha256, size under 25 MB), with its curve and plot, and
    loads into its method; its card names a clean git revision and the training side of its split."""
    from bench.methods.registry import methods

    cards = zoo.entries(zoo.ZOO_DIR)
    assert cards, "models/zoo holds no card"
    for card in cards:
        stem = card["checkpoint"][:-3]
        ckpt = zoo.ZOO_DIR / card["checkpoint"]
        assert zoo.sha256_file(ckpt) == card["sha256"] and ckpt.stat().st_size == card["size_bytes"] < 25e6, stem
        rows = list(csv.DictReader(open(zoo.ZOO_DIR / card["curve"])))
        assert len(rows) == card["steps"] and (zoo.ZOO_DIR / card["plot"]).exists(), stem
        assert card["split_side"] == "train" and card["git_dirty"] is False, stem
        m = methods.get(card["method"])(seed=card["seed"])
        m.load(ckpt)
        assert json.loads(json.dumps(m.config_dict())) == card["config"], stem
