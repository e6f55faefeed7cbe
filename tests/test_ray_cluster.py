"""Grids on a real two-node Ray cluster on this machine, whose worker node sees neither the driver's store, nor
its data, nor its cache (bench.run.remote).

The head node has no CPUs, so every cell runs on the worker node. That node is started in a mount namespace of
its own with an empty tmpfs over the driver's folder (store, BENCH_DATA, BENCH_CACHE), a HOME and a BENCH_CACHE
of its own: the real dataset must be shipped from the driver, the simulated one regenerated there, and the
results must come back to the driver's store. The nodes are stopped by the processes this module started. Skipped
with the reason where Ray, ``unshare`` or a private mount cannot start.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests.conftest import SAMPLES

ray = pytest.importorskip("ray")

REPO = Path(__file__).resolve().parents[1]
RAY_BIN = Path(sys.executable).with_name("ray")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    """Stop a `ray start --block` we started: SIGTERM to its process group (it stops the node's processes)."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=15)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    if shutil.which("unshare") is None:
        pytest.skip("unshare is not available: no private mount namespace for the worker node")
    probe = subprocess.run(["unshare", "--mount", "--propagation", "private", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a private mount namespace here: {probe.stderr.decode()[:200]}")
    root = tmp_path_factory.mktemp("raycluster")
    driver = root / "driver"
    (driver / "data").mkdir(parents=True)
    shutil.copytree(SAMPLES / "aistpp", driver / "data" / "aistpp")      # the driver's copy of a real set
    port = _free_port()
    # a Ray temp folder of its own (short: Ray's sockets live there), so no other Ray user on this machine joins
    # this cluster by accident, nor this cluster theirs
    ray_tmp = Path(f"/tmp/hri-ray-{port}")
    ray_tmp.mkdir(exist_ok=True)
    base = {k: v for k, v in os.environ.items() if not k.startswith(("RAY_", "BENCH_"))}
    base.update(RAY_TMPDIR=str(ray_tmp), RAY_AUTH_MODE="disabled", RAY_USAGE_STATS_ENABLED="0")
    head = subprocess.Popen([str(RAY_BIN), "start", "--head", "--num-cpus", "0", "--port", str(port),
                             "--node-ip-address", "127.0.0.1", "--include-dashboard=false", "--block"],
                            env={**base, "HOME": str(root / "head_home")}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT, start_new_session=True)
    worker_env = {**base, "HOME": str(root / "worker_home"), "BENCH_CACHE": str(root / "worker_cache")}
    hide = f"mount -t tmpfs tmpfs {driver} && exec {RAY_BIN} start --address 127.0.0.1:{port} --num-cpus 2 " \
           f"--node-ip-address 127.0.0.1 --block"
    worker = None
    try:
        time.sleep(3)
        worker = subprocess.Popen(["unshare", "--mount", "--propagation", "private", "sh", "-c", hide],
                                  env=worker_env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                                  start_new_session=True)
        env = {"BENCH_DATA": str(driver / "data"), "BENCH_CACHE": str(driver / "cache")}
        deadline = time.time() + 90
        while True:
            probe = subprocess.run([sys.executable, "-c", "import ray; ray.init(address='127.0.0.1:%d', "
                                    "log_to_driver=False); print(sum(n['Alive'] for n in ray.nodes()))" % port],
                                   capture_output=True, text=True, env={**base, **env})
            if probe.stdout.strip() == "2":
                break
            if time.time() > deadline or head.poll() is not None or worker.poll() is not None:
                pytest.skip(f"the two-node Ray cluster did not start: {probe.stderr[-300:]}")
            time.sleep(2)
        yield {"address": f"127.0.0.1:{port}", "driver": driver, "env": env, "base": base, "root": root,
               "hide": hide.split(" && ")[0]}
    finally:
        for proc in (worker, head):
            if proc is not None:
                _stop(proc)
        shutil.rmtree(ray_tmp, ignore_errors=True)


def _drive(cluster, code: str, timeout: float = 600) -> object:
    """Run ``code`` as a driver process on the cluster (its own Ray client state and the driver's environment)
    and return the JSON it prints last."""
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=REPO, capture_output=True, text=True,
                         env={**cluster["base"], **cluster["env"]}, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_worker_node_sees_none_of_the_drivers_folders(cluster):
    seen, cache, data = _drive(cluster, f"""
        import json, os, ray
        ray.init(address={cluster['address']!r}, log_to_driver=False)

        @ray.remote(num_cpus=1)
        def look(paths):
            return [os.path.exists(p) for p in paths], os.environ.get("BENCH_CACHE"), os.environ.get("BENCH_DATA")

        print(json.dumps(ray.get(look.remote([{str(cluster['driver'] / 'data' / 'aistpp')!r}]))))
    """)
    assert seen == [False] and cache != cluster["env"]["BENCH_CACHE"] and data is None


CELLS = [("hold-last", "aistpp"), ("ekf", "aistpp"), ("hold-last", "aistpp-sim")]
_GRID = """
    import json
    from bench.run.grid import expand, run_grid
    cells = [c for m, d in {cells!r} for c in expand([m], [d], task="fusion")]
    out = run_grid(cells, store={store!r}, executor="ray", address={address!r})
    print(json.dumps([[o.status, o.error] for o in out]))
"""


def test_a_grid_through_the_cluster_lands_in_the_drivers_store(cluster, tmp_path):
    from bench.run.grid import expand, run_grid
    from bench.run.store import Store

    root = cluster["driver"] / "store"
    code = _GRID.format(cells=CELLS, store=str(root), address=cluster["address"])
    outcomes = _drive(cluster, code)
    assert [s for s, _ in outcomes] == ["ran"] * 3, outcomes
    store = Store(root)
    seq = Store(tmp_path / "sequential")     # the same cells, one after another, here (the driver's data)
    os.environ["BENCH_DATA"] = cluster["env"]["BENCH_DATA"]
    try:
        run_grid([c for m, d in CELLS for c in expand([m], [d], task="fusion")], store=seq, workers=1)
    finally:
        del os.environ["BENCH_DATA"]
    assert [p.name for p, _ in store.records()] == [p.name for p, _ in seq.records()]
    for (path, rec), (_, ref) in zip(store.records(), seq.records()):
        assert [(m.name, m.value) for m in rec.metrics] == [(m.name, m.value) for m in ref.metrics], path.name
        assert len(store.load_predictions(rec)) == len(seq.load_predictions(ref)) > 0
    how = {r.key.dataset: r.provenance["data_on_worker"][r.key.dataset] for _, r in store.records()}
    assert how == {"aistpp": "shipped from the driver", "aistpp-sim": "regenerated by the simulator"}
    # stored cells are never submitted again
    assert [s for s, _ in _drive(cluster, code)] == ["skipped"] * 3


def test_a_driver_killed_mid_grid_keeps_what_reached_it(cluster):
    """SIGKILL the driver once its first record is stored; a rerun skips the cells already stored, runs the
    rest, and nothing partial is left in the store."""
    from bench.run.grid import expand
    from bench.run.store import Store

    root = cluster["driver"] / "killed"
    cells = expand(["hold-last", "ekf"], ["aistpp-sim"], seeds=[0, 1], task="fusion")
    script = textwrap.dedent(f"""
        from bench.run.grid import expand, run_grid
        cells = expand(["hold-last", "ekf"], ["aistpp-sim"], seeds=[0, 1], task="fusion")
        run_grid(cells, store={str(root)!r}, executor="ray", address={cluster['address']!r})
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=REPO,
                            env={**cluster["base"], **cluster["env"]}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    records = root / "records"
    deadline = time.time() + 300
    while not (records.is_dir() and any(records.glob("*.json"))):
        assert proc.poll() is None, "the driver finished before it could be killed"
        assert time.time() < deadline
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {p.stem for p in records.glob("*.json")}
    assert 1 <= len(before) < len(cells)
    outcomes = _drive(cluster, f"""
        import json
        from bench.run.grid import expand, run_grid
        cells = expand(["hold-last", "ekf"], ["aistpp-sim"], seeds=[0, 1], task="fusion")
        out = run_grid(cells, store={str(root)!r}, executor="ray", address={cluster['address']!r})
        print(json.dumps([[o.status, o.record] for o in out]))
    """)
    stems = [Path(r).stem for _, r in outcomes]
    assert {s for s, (status, _) in zip(stems, outcomes) if status == "skipped"} == before
    assert all(status in ("ran", "skipped") for status, _ in outcomes) and len(set(stems)) == len(cells)
    store = Store(root)
    for _, rec in store.records():
        store.load_predictions(rec)                      # each record's predictions are there and intact
    leftovers = [p.name for p in root.rglob("*") if p.is_file() and not p.name.endswith((".json", ".npz", ".lock"))]
    assert not leftovers, leftovers
    assert json.loads((records / f"{stems[0]}.json").read_text())["provenance"]["data_on_worker"]


def test_a_worker_node_lost_mid_cell_costs_that_cell_one_retry(cluster):
    """A second worker node (1 CPU) joins; of three cells started at once on the three CPUs one runs there, and
    that node is killed (SIGKILL to its raylet and workers) while the cell is generating its data. Every cell
    still lands, the lost one retried on the surviving node: no record names the lost node."""
    from bench.run.store import Store

    b_env = {**cluster["base"], "HOME": str(cluster["root"] / "b_home"), "BENCH_CACHE": str(cluster["root"] / "b_cache")}
    start_b = f"{cluster['hide']} && exec {RAY_BIN} start --address {cluster['address']} --num-cpus 1 " \
              "--node-ip-address 127.0.0.1 --block"
    node_b = subprocess.Popen(["unshare", "--mount", "--propagation", "private", "sh", "-c", start_b], env=b_env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        ids = _drive(cluster, f"""
            import json, time, ray
            ray.init(address={cluster['address']!r}, log_to_driver=False)
            deadline = time.time() + 90
            while sum(n["Alive"] for n in ray.nodes()) < 3 and time.time() < deadline:
                time.sleep(1)
            print(json.dumps([n["NodeID"][:12] for n in ray.nodes() if n["Alive"] and n["Resources"].get("CPU") == 1]))
        """)
        assert len(ids) == 1, "the second worker node did not join"
        root = cluster["driver"] / "lost"
        cells = [("ekf", "aistpp-sim"), ("ekf-ca", "aistpp-sim"), ("hold-last", "aistpp-sim")]
        code = _GRID.format(cells=cells, store=str(root), address=cluster["address"])
        driver = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], cwd=REPO, text=True,
                                  env={**cluster["base"], **cluster["env"]}, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE)
        # wait until a cell is under way there (it generates the simulated set in that node's own cache), then
        # kill the node mid-cell
        deadline = time.time() + 120
        while not any((cluster["root"] / "b_cache").rglob("*aistpp-sim*")):
            assert driver.poll() is None and time.time() < deadline, "no cell started on the second node"
            time.sleep(0.1)
        os.killpg(node_b.pid, signal.SIGKILL)
        out, err = driver.communicate(timeout=300)
        assert driver.returncode == 0, err[-3000:]
        assert [s for s, _ in json.loads(out.strip().splitlines()[-1])] == ["ran"] * 3
        nodes = [r.provenance["worker_node"] for _, r in Store(root).records()]
        assert len(nodes) == 3 and not any(ids[0] in n for n in nodes), nodes
    finally:
        _stop(node_b)
