"""The fusion sensor sweep: same numbers as the task at the protocol's phone model, crossovers, clear refusals."""

import json
from dataclasses import replace

import numpy as np
import pytest

from bench.report.fusion_sensors import SweepResult, crossovers, sweep_sensors
from bench.methods.dlsam import DLSAM
from bench.methods.ekf import EKF
from bench.methods.hold_last import HoldLast
from bench.cli import main
from bench.core.errors import ConfigError
from bench.tasks.fusion import FusionTask


def test_the_protocol_point_reproduces_the_task_scores(aistpp_episodes):
    """At the protocol's own phone model (3 cm white, 2 cm drift) the sweep gives the task's numbers exactly."""
    result = sweep_sensors(aistpp_episodes, [HoldLast, EKF], dataset="aistpp", dataset_revision="r",
                           noise=(0.03,), drift=(0.02,), seeds=(0,))
    task = FusionTask()
    eps = task.prepare(aistpp_episodes, seed=0)
    for cls in (HoldLast, EKF):
        want = {v.name: v.value for v in task.score(eps, cls().predict(eps), seed=0) if "[" not in v.name}
        got = {r["metric"]: r["value"] for r in result.rows if r["method"] == cls.name}
        assert got == want


def test_a_quieter_phone_changes_the_numbers(aistpp_episodes):
    result = sweep_sensors(aistpp_episodes, [HoldLast], dataset="aistpp", dataset_revision="r",
                           noise=(0.005, 0.03), drift=(0.0,), seeds=(0,))
    means = result.means()
    by_noise = means[means["metric"] == "mpjpe@100ms"].set_index("noise_std")["mean"]
    assert by_noise[0.005] < by_noise[0.03]          # hold-last shows the phone's noise on the unseen joints


def _result(gaps_by_drift):
    rows = []
    for d, gaps in gaps_by_drift.items():
        for n, g in zip((0.01, 0.02, 0.03), gaps):
            rows += [{"method": "hold-last", "noise_std": n, "drift_std": d, "seed": 0, "metric": "mpjpe@100ms",
                      "value": 0.05},
                     {"method": "ekf", "noise_std": n, "drift_std": d, "seed": 0, "metric": "mpjpe@100ms",
                      "value": 0.05 + g}]
    return SweepResult(rows, "x", "r", ("hold-last", "ekf"), "hold-last", (0.01, 0.02, 0.03),
                       tuple(gaps_by_drift), (0,), 0.5, "h")


def test_crossover_is_interpolated_between_grid_points():
    out = {c["drift_std"]: c for c in crossovers(_result({0.0: (-0.01, 0.01, 0.02), 0.02: (0.01, 0.02, 0.03),
                                                          0.04: (-0.03, -0.02, -0.01)}))}
    assert out[0.0]["crossover_noise_std"] == pytest.approx(0.015)
    assert out[0.02]["crossover_noise_std"] is None and not out[0.02]["beats_at_lowest"]
    assert out[0.04]["crossover_noise_std"] is None and out[0.04]["beats_at_highest"]


def test_refusals_name_the_problem(aistpp_episodes):
    with pytest.raises(ConfigError, match="learns from training data"):
        sweep_sensors(aistpp_episodes, [HoldLast, DLSAM], dataset="aistpp", dataset_revision="r")
    with pytest.raises(ConfigError, match="reference method 'hold-last'"):
        sweep_sensors(aistpp_episodes, [EKF], dataset="aistpp", dataset_revision="r")
    with pytest.raises(ConfigError, match="--noise"):
        sweep_sensors(aistpp_episodes, [HoldLast], dataset="aistpp", dataset_revision="r", noise=(-0.01,))
    with pytest.raises(ConfigError, match="in metres per axis: 2 m is not a body tracker's error"):
        sweep_sensors(aistpp_episodes, [HoldLast], dataset="aistpp", dataset_revision="r", noise=(2.0,))


def test_cli_writes_table_files_and_provenance(tmp_path, capsys):
    rc = main(["sweep-sensors", "--methods", "hold-last,ekf", "--noise", "0.005,0.03", "--drift", "0",
               "--seeds", "0", "--out", str(tmp_path)])
    assert rc == 0
    doc = json.loads((tmp_path / "fusion_sensors.json").read_text())
    assert doc["dataset"] == "aistpp" and doc["synthetic_streams"] and doc["provenance"]["git_sha"] is not None
    assert len(doc["rows"]) == 2 * 2 * 6           # methods x noise levels x (3 metrics x 2 delays)
    assert {c["drift_std"] for c in doc["crossovers"]["mpjpe@100ms"]} == {0.0}
    csv = (tmp_path / "fusion_sensors.csv").read_text().splitlines()
    assert csv[0] == "method,noise_std,drift_std,metric,mean,std,count" and len(csv) == 1 + 2 * 2 * 6
    assert (tmp_path / "fusion_sensors.png").stat().st_size > 1000
    assert "mpjpe@100ms" in capsys.readouterr().out
    assert main(["sweep-sensors", "--noise", "a,b", "--out", str(tmp_path)]) == 2
    assert np.isfinite([r["value"] for r in doc["rows"]]).all()


def test_recorded_streams_are_set_aside_so_the_noise_level_matters(aistpp_episodes):
    """A dataset's own streams would make every noise level score the same; the sweep simulates them instead."""
    task = FusionTask()
    recorded = [replace(ep, id=ep.id.split("@")[0], labels={}) for ep in task.prepare(aistpp_episodes, seed=9)[:1]]
    result = sweep_sensors(recorded, [HoldLast], dataset="x", dataset_revision="r", noise=(0.005, 0.05), drift=(0.0,),
                           seeds=(0,))
    assert result.recorded_streams_set_aside == 1
    means = result.means()
    by_noise = means[means["metric"] == "mpjpe_unseen@100ms"].set_index("noise_std")["mean"]
    assert by_noise[0.005] < by_noise[0.05]
