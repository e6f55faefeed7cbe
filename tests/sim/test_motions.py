import numpy as np
import pytest

from bench.sim.body import SIM_JOINTS
from bench.sim.motions import CLASSES, MOTIONS, generate
from bench.sim.subjects import SubjectProfile, sample_subjects

_I = {n: i for i, n in enumerate(SIM_JOINTS)}
HANDS = [_I["left_hand"], _I["right_hand"]]


def test_class_registry_names_every_class_of_the_papers():
    assert len(CLASSES["kard"]) == 18 and CLASSES["kard"][0] == "Horizontal arm wave"
    assert CLASSES["kard"][17] == "Stand up"
    assert len(CLASSES["cad60"]) == 14 and "cooking (chopping)" in CLASSES["cad60"]
    assert CLASSES["service"] == ("Hello", "Stop", "Call", "Pointing", "Going", "Coming", "No Activity")
    assert CLASSES["gestures"] == ("Help", "WantStandUp", "PerformTask", "WantSitDown", "ComeCloser", "ComeHere",
                                   "LetsGo", "Park")
    assert set(CLASSES["dance"]) == {"jump", "spin", "Thomas total spin", "up-down", "box step", "running man"}
    assert {"walking", "sitting", "talking", "squatting", "throwing", "serving"} <= set(CLASSES["dlsam"])


SUBJECTS = sample_subjects(3, seed=0, elderly_fraction=1 / 3)
ALL = [(ds, name) for ds, names in CLASSES.items() for name in names]


@pytest.mark.parametrize("ds,name", ALL, ids=[f"{d}:{n}" for d, n in ALL])
def test_every_class_moves_plausibly(ds, name):
    spec = MOTIONS[ds][name]
    for k, subj in enumerate(SUBJECTS):
        m = generate(spec, subj, np.random.default_rng(k), fps=30.0, tempo="fast" if spec.rhythmic else "normal")
        j = m.joints
        assert np.isfinite(j).all() and j.shape[1:] == (len(SIM_JOINTS), 3)
        speed = np.linalg.norm(np.diff(j, axis=0), axis=-1) * 30.0
        assert speed.max() < 10.0, f"{name}: {speed.max():.1f} m/s"
        assert j[..., 1].min() > -0.03                          # nothing sinks into the floor
        feet = j[:, [_I[n] for n in ("left_heel", "left_toe", "right_heel", "right_toe")], 1]
        assert feet.min() > -0.03
        assert np.ptp(j[:, HANDS], axis=0).max() > 0.01 or name in ("still", "No Activity")


def _hand_stats(subj, names=("High arm wave", "Draw X", "Drink", "Hand Clap", "Toss Paper")):
    speeds, ranges = [], []
    for k, name in enumerate(names):
        m = generate(MOTIONS["kard"][name], subj, np.random.default_rng(k))
        rel = m.joints[:, HANDS] - m.joints[:, [_I["pelvis"]]]
        speeds.append(np.linalg.norm(np.diff(m.joints[:, HANDS], axis=0), axis=-1).mean() * 30)
        ranges.append(np.ptp(rel, axis=0).max())
    return np.mean(speeds), np.mean(ranges)


def test_elderly_move_slower_and_smaller_with_tremor():
    subs = sample_subjects(10, seed=3, elderly_fraction=0.5)
    old = [_hand_stats(s) for s in subs if s.elderly]
    young = [_hand_stats(s) for s in subs if not s.elderly]
    assert np.mean([o[0] for o in old]) < 0.85 * np.mean([y[0] for y in young])
    assert np.mean([o[1] for o in old]) < 0.9 * np.mean([y[1] for y in young])
    e = next(s for s in subs if s.elderly)
    assert 4.0 <= e.tremor_hz <= 6.5 and 0.001 <= e.tremor_amp <= 0.01
    # the tremor shows as a spectral peak at its frequency in the hand of a still elderly subject
    m = generate(MOTIONS["cad60"]["still"], e, np.random.default_rng(0), fps=60.0)
    x = m.joints[:, _I["left_hand"]] - m.joints[:, _I["left_elbow"]]
    spec = np.abs(np.fft.rfft(x - x.mean(0), axis=0)).sum(-1)
    f = np.fft.rfftfreq(len(x), 1 / 60.0)
    band = (f > 2.5)
    assert abs(f[band][spec[band].argmax()] - e.tremor_hz) < 0.6


def test_left_handed_performers_are_mirrored():
    right = SubjectProfile("r", 1.75)
    left = SubjectProfile("r", 1.75, handedness="left")
    mr = generate(MOTIONS["kard"]["High arm wave"], right, np.random.default_rng(0))
    ml = generate(MOTIONS["kard"]["High arm wave"], left, np.random.default_rng(0))
    assert mr.joints[:, _I["right_hand"], 1].max() > 1.8 > mr.joints[:, _I["left_hand"], 1].max()
    assert ml.joints[:, _I["left_hand"], 1].max() > 1.8 > ml.joints[:, _I["right_hand"], 1].max()
    assert np.allclose(ml.joints[:, _I["left_hand"], 1], mr.joints[:, _I["right_hand"], 1], atol=1e-9)


def test_sit_down_ends_seated_and_stand_up_ends_standing():
    s = SubjectProfile("x", 1.75)
    down = generate(MOTIONS["kard"]["Sit down"], s, np.random.default_rng(0)).joints
    up = generate(MOTIONS["kard"]["Stand up"], s, np.random.default_rng(0)).joints
    pelvis = _I["pelvis"]
    assert down[0, pelvis, 1] > 0.85 and 0.4 < down[-1, pelvis, 1] < 0.6
    assert up[-1, pelvis, 1] > 0.85 and 0.4 < up[0, pelvis, 1] < 0.6


def test_bad_tempo_is_rejected():
    with pytest.raises(ValueError, match="tempo must be one of"):
        generate(MOTIONS["dance"]["jump"], SubjectProfile("x", 1.7), np.random.default_rng(0), tempo="allegro")
