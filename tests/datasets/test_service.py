"""Paper 003's service-robot set: the CAD-60 files with its own 7 activities, and its simulated copy."""

import collections
from dataclasses import replace

import numpy as np
import pytest

from bench.datasets.service import ACTIVITIES, KIND, ServiceRobot, read_activity_labels, write
from bench.core.errors import DatasetError
from bench.datasets.registry import datasets
from bench.geometry.skeletons import CAD60
from bench.core.types import Episode


def _episodes(per_class: int = 1, persons: int = 4, frames: int = 6, seed: int = 0) -> list[Episode]:
    """Hand-made episodes: random NITE-like joints (metres), rotations and 0/1 confidences."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(1, persons + 1):
        for activity in ACTIVITIES:
            for r in range(per_class):
                q, _ = np.linalg.qr(rng.normal(size=(frames, 11, 3, 3)))          # (T, 11, 3, 3) orthonormal
                out.append(Episode(
                    id=f"{activity}-{k}-{r}", dataset="service", subject=f"Person{k}", fps=30.0, skeleton=CAD60,
                    labels={"action": activity}, joints3d=rng.normal([0, 0, 2.5], 0.5, (frames, 15, 3)),
                    confidence=rng.integers(0, 2, (frames, 15)).astype(float),
                    meta={"orientations": q, "orientation_confidence": np.ones((frames, 11))}))
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    root = tmp_path_factory.mktemp("service")
    eps = _episodes(per_class=2)
    write(eps, root)
    return root, eps


def test_written_copy_reads_back_within_the_format_precision(written):
    root, src = written
    ds = ServiceRobot(root)
    eps = ds.episodes()
    assert len(eps) == len(src) == 4 * 7 * 2
    assert {e.subject for e in eps} == {"Person1", "Person2", "Person3", "Person4"}
    assert collections.Counter(e.labels["action"] for e in eps) == {a: 8 for a in ACTIVITIES}
    assert all(e.labels["kind"] == KIND[e.labels["action"]] for e in eps)
    # the writer keeps per-person file order: match each read episode to its source by person and position
    for subject in ("Person1", "Person4"):
        got = [e for e in eps if e.subject == subject]
        want = [e for e in src if e.subject == subject]
        for g, w in zip(got, want):
            assert g.labels["action"] == w.labels["action"] and len(g.id) == 10 and g.fps == 30.0
            np.testing.assert_allclose(g.joints3d, w.joints3d, atol=1e-6)          # 1 µm in the file
            np.testing.assert_array_equal(g.confidence, w.confidence)
            np.testing.assert_allclose(g.meta["orientations"], w.meta["orientations"], atol=1e-6)
    assert ds.revision == ServiceRobot(root).revision
    assert len(ServiceRobot(root, classes="activities").episodes()) == 4 * 6 * 2


def test_label_files_name_only_the_seven_activities(written, tmp_path):
    root, _ = written
    label = root / "data2" / "activityLabel.txt"
    lines = label.read_text().splitlines()
    assert lines[-1] == "END" and all(read_activity_labels(label)[i][1] == ln.split(",")[1]
                                      for i, ln in enumerate(lines[:-1]))
    for bad in ("still", "Waving", "hello"):                 # a CAD-60 label, an unknown one, the wrong case
        copy = tmp_path / bad / "activityLabel.txt"
        copy.parent.mkdir()
        seq = lines[2].split(",")[0]
        copy.write_text("\n".join(lines[:2] + [f"{seq},{bad},"] + lines[3:]) + "\n")
        with pytest.raises(DatasetError, match=rf"{bad}/activityLabel.txt:3: unknown activity '{bad}'; "
                                               rf"expected one of: Hello, Stop, .* No Activity"):
            read_activity_labels(copy)
    cut = tmp_path / "cut.txt"
    cut.write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(DatasetError, match=r"cut.txt:\d+: expected a final line 'END'"):
        read_activity_labels(cut)
    short = tmp_path / "short.txt"
    short.write_text("12345,Hello,\nEND\n")
    with pytest.raises(DatasetError, match=r"short.txt:1: expected a sequence id of exactly 10 digits, found '12345'"):
        read_activity_labels(short)


def test_the_adapter_reports_a_bad_label_with_file_and_line(written, tmp_path):
    root, eps = written
    write(eps[:14], tmp_path / "copy")                      # Person1, every activity twice
    label = tmp_path / "copy" / "data1" / "activityLabel.txt"
    label.write_text(label.read_text().replace("Pointing", "Dance", 1))
    with pytest.raises(DatasetError, match=r"data1/activityLabel.txt:7: unknown activity 'Dance'"):
        ServiceRobot(tmp_path / "copy").episodes()
    with pytest.raises(DatasetError, match="unknown activity 'still'"):
        write([replace(eps[0], labels={"action": "still"})], tmp_path / "other")
    with pytest.raises(DatasetError, match="new or empty folder"):
        write(eps[:1], root)
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="expected folders data1/"):
        ServiceRobot(tmp_path / "empty").episodes()


def test_splits(written):
    root, _ = written
    ds = ServiceRobot(root)
    folds = ds.folds("loso")
    assert len(folds) == 4
    assert [{e.subject for e in test} for _, test in folds] == [{f"Person{k}"} for k in range(1, 5)]
    assert all(len(train) == 42 and len(test) == 14 for train, test in folds)
    train, test = ds.split("random-75-25")
    assert len(test) == 14 and not {e.id for e in train} & {e.id for e in test}
    assert collections.Counter(e.labels["action"] for e in test) == {a: 2 for a in ACTIVITIES}   # 8 per class
    assert ds.resolve_split(None, "loso") == "loso"
    assert "paper 003" in ds.split_protocols()["random-75-25"].description


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("BENCH_CACHE", str(tmp_path_factory.mktemp("cache")))
        ds = datasets.get("service-sim")()
        ds.episodes()
    return ds


def test_sim_set_has_seven_classes_and_four_persons(sim):
    info = sim.info()
    assert sim.synthetic and info.synthetic and info.fps == (30.0,)
    assert set(info.classes) == set(ACTIVITIES) and len(info.classes) == 7
    assert info.subjects == ("Person1", "Person2", "Person3", "Person4") and len(sim.folds("loso")) == 4
    counts = collections.Counter((e.subject, e.labels["action"]) for e in sim.episodes())
    assert set(counts.values()) == {3} and len(counts) == 28
    ep = sim.episodes()[0]
    assert ep.joints3d_true.shape == ep.joints3d.shape and ep.angles.shape == (ep.num_frames, 4)
    # dynamic takes leave the view at times: NITE holds the joints there and says so in pos_conf
    going = [e for e in sim.episodes() if e.labels["kind"] == "dynamic"]
    assert np.mean([(e.confidence == 0).mean() for e in going]) > 0.05


def test_sim_classes_are_learnable(sim):
    """Nearest centroid on torso-relative raw joints (20 frames resampled), leave-one-person-out."""
    torso = CAD60.index("TORSO")

    def features(ep):
        at = np.linspace(0, ep.num_frames - 1, 20).round().astype(int)
        return (ep.joints3d[at] - ep.joints3d[at, torso:torso + 1]).ravel()     # (20 * 15 * 3,) metres

    hits = []
    for train, test in sim.folds("loso"):
        names = sorted({e.labels["action"] for e in train})
        centroids = np.stack([np.mean([features(e) for e in train if e.labels["action"] == c], axis=0)
                              for c in names])
        hits += [names[int(np.argmin(np.linalg.norm(centroids - features(e), axis=1)))] == e.labels["action"]
                 for e in test]
    # chance is 1/7 (0.14); measured 0.68 on the registered copy
    assert len(hits) == 84 and np.mean(hits) > 0.4
