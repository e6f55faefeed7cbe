import json

from bench.cli import main
from bench.report.latency_gate import check, fingerprint, update


def _bench_json(path, medians):
    path.write_text(json.dumps({"benchmarks": [
        {"name": n, "fullname": f"benchmarks/x.py::{n}", "stats": {"median": s}} for n, s in medians.items()]}))
    return path


def test_gate_fails_only_beyond_the_ratio_and_only_on_the_same_machine(tmp_path):
    base = tmp_path / "latency_baseline.json"
    update(_bench_json(tmp_path / "a.json", {"t[ekf]": 0.001, "t[hold-last]": 0.00001}), base)
    ok = _bench_json(tmp_path / "b.json", {"t[ekf]": 0.0025, "t[hold-last]": 0.00001, "t[new]": 1.0})
    same, findings = check(ok, base)
    assert same and [f.status for f in findings] == ["ok", "ok", "new"]
    assert main(["latency-check", str(ok), "--baseline", str(base)]) == 0

    slow = _bench_json(tmp_path / "c.json", {"t[ekf]": 0.004, "t[hold-last]": 0.00001})
    assert main(["latency-check", str(slow), "--baseline", str(base)]) == 1
    assert main(["latency-check", str(slow), "--baseline", str(base), "--ratio", "5"]) == 0

    other = json.loads(base.read_text())
    other["machine"] = {**fingerprint(), "cpu": "some other CPU"}
    base.write_text(json.dumps(other))
    assert main(["latency-check", str(slow), "--baseline", str(base)]) == 0   # reported, not gated
    (tmp_path / "bad.json").write_text("{}")
    assert main(["latency-check", str(tmp_path / "bad.json"), "--baseline", str(base)]) == 2
