import json

from bench.cli import main
from bench.report.latency_gate import baselines, check, machine_kind, update


def _bench_json(path, medians):
    path.write_text(json.dumps({"benchmarks": [
        {"name": n, "fullname": f"benchmarks/x.py::{n}", "stats": {"median": s}} for n, s in medians.items()]}))
    return path


def test_gate_fails_only_beyond_the_ratio_and_only_against_its_own_machine_kind(tmp_path, monkeypatch):
    base = tmp_path / "latency_baseline.json"
    update(_bench_json(tmp_path / "a.json", {"t[ekf]": 0.001, "t[hold-last]": 0.00001}), base)
    ok = _bench_json(tmp_path / "b.json", {"t[ekf]": 0.0025, "t[hold-last]": 0.00001, "t[new]": 1.0})
    same, findings = check(ok, base)
    assert same and [f.status for f in findings] == ["ok", "ok", "new"]
    assert main(["latency-check", str(ok), "--baseline", str(base)]) == 0

    slow = _bench_json(tmp_path / "c.json", {"t[ekf]": 0.004, "t[hold-last]": 0.00001})
    assert main(["latency-check", str(slow), "--baseline", str(base)]) == 1
    assert main(["latency-check", str(slow), "--baseline", str(base), "--ratio", "5"]) == 0

    # Another CPU: compared with its own baseline, which --update adds beside this machine's.
    from bench.report import latency_gate

    here = machine_kind()
    real = latency_gate.fingerprint
    monkeypatch.setattr(latency_gate, "fingerprint", lambda: {**real(), "cpu": "Other CPU", "cpu_count": 16})
    assert machine_kind() == "Other CPU x 16"
    assert main(["latency-check", str(slow), "--baseline", str(base)]) == 0   # no baseline for it yet: reported
    same, findings = check(slow, base)
    assert not same and {f.status for f in findings} == {"new"}
    update(_bench_json(tmp_path / "d.json", {"t[ekf]": 0.0001, "t[hold-last]": 0.000001}), base)
    assert set(baselines(base)) == {here, "Other CPU x 16"}
    assert main(["latency-check", str(ok), "--baseline", str(base)]) == 1      # 25x its own kind's ekf median
    monkeypatch.setattr(latency_gate, "fingerprint", real)
    assert main(["latency-check", str(ok), "--baseline", str(base)]) == 0      # this machine: its own baseline
    assert baselines(base)[here]["median_ms"]["benchmarks/x.py::t[ekf]"] == 1.0


def test_a_baseline_of_the_one_machine_form_reads_as_that_machine_kind(tmp_path):
    base = tmp_path / "old.json"
    base.write_text(json.dumps({"schema_version": 1, "machine": {"cpu": "AMD EPYC", "cpu_count": 2},
                                "median_ms": {"a": 1.0}}))
    assert baselines(base) == {"AMD EPYC x 2": {"machine": {"cpu": "AMD EPYC", "cpu_count": 2},
                                                "median_ms": {"a": 1.0}}}
    base.write_text(json.dumps({"schema_version": 2, "machines": {"k": {"median_ms": {"a": "fast"}}}}))
    assert main(["latency-check", str(base), "--baseline", str(base)]) == 2
    (tmp_path / "bad.json").write_text("{}")
    assert main(["latency-check", str(tmp_path / "bad.json"), "--baseline", str(base)]) == 2
