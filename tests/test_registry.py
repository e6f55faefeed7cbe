import subprocess
import sys
import textwrap

import pytest

from bench.core.errors import RegistryError
from bench.core.registry import Registry
from bench.run.plugins import load_plugins, reset_plugins_for_tests


def test_register_get_and_duplicate():
    r: Registry = Registry("widget")

    @r.register("spanner", description="turns nuts")
    class Spanner:
        pass

    assert r.get("spanner") is Spanner
    with pytest.raises(RegistryError, match="already registered"):
        r.register("spanner", object())


def test_unknown_name_suggests_close_match():
    r: Registry = Registry("method", {"hold-last": ("bench.methods.hold_last:HoldLast", "ref")})
    with pytest.raises(RegistryError, match=r"unknown method name 'hold-lst'; did you mean 'hold-last'\?"):
        r.get("hold-lst")


def test_lazy_entry_imports_on_first_get():
    r: Registry = Registry("thing", {"json-dumps": ("json:dumps", "stdlib")})
    import json

    assert r.get("json-dumps") is json.dumps
    bad: Registry = Registry("thing", {"nope": ("json:no_such_attr", "broken")})
    with pytest.raises(RegistryError, match="does not exist"):
        bad.get("nope")


def test_builtin_registries_resolve_every_entry():
    from bench.methods.base import Method
    from bench.datasets.base import Dataset
    from bench.metrics.base import Metric
    from bench.methods.registry import methods as baselines
    from bench.datasets.registry import datasets
    from bench.metrics.registry import metrics

    for name in datasets:
        assert issubclass(datasets.get(name), Dataset) and datasets.get(name).name == name
    for name in baselines:
        cls = baselines.get(name)
        assert issubclass(cls, Method) and cls.name == name and cls.tasks
    for name in metrics:
        assert isinstance(metrics.get(name), Metric)


@pytest.fixture
def demo_plugin(tmp_path, monkeypatch):
    """An installed third-party package whose ``bench.plugins`` entry point registers the method "demo-plugin"."""
    dist = tmp_path / "bench_plugin_demo-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: bench-plugin-demo\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[bench.plugins]\ndemo = bench_plugin_demo:register\n")
    (tmp_path / "bench_plugin_demo.py").write_text(textwrap.dedent("""
        from bench.methods.hold_last import HoldLast
        class Demo(HoldLast):
            name = "demo-plugin"
        def register(datasets, methods, metrics):
            methods.register("demo-plugin", Demo, description="from a plugin")
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    from bench.methods.registry import methods

    reset_plugins_for_tests()
    try:
        yield methods
    finally:
        methods._entries.pop("demo-plugin", None)
        methods._loaded.pop("demo-plugin", None)
        reset_plugins_for_tests()


def test_entry_point_plugin_registers(demo_plugin):
    """A third-party package adds a method through the bench.plugins entry-point group."""
    assert "demo-plugin" not in demo_plugin      # the registry itself loads nothing: the composition root does
    load_plugins()
    assert "demo-plugin" in demo_plugin
    assert demo_plugin.get("demo-plugin").name == "demo-plugin"


def test_a_cell_finds_a_plugin_method_without_a_prior_load(demo_plugin):
    """The runner loads the plugins before it looks the method up (the CLI is not the only way in)."""
    from bench.run.runner import _plan

    plan = _plan("demo-plugin", "aistpp", None, None, 0, 1, None)
    assert plan.method_cls.name == "demo-plugin" and plan.key.method == "demo-plugin"


@pytest.mark.parametrize("what", ["datasets", "methods", "metrics", "tasks"])
def test_bench_ls_imports_no_torch(what):
    code = textwrap.dedent(f"""
        import sys
        from bench.cli import main
        rc = main(["ls", "{what}"])
        assert rc == 0
        heavy = [m for m in ("torch", "cv2", "mediapipe", "ray") if m in sys.modules]
        print("HEAVY:", heavy)
        sys.exit(1 if heavy else 0)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


def test_tasks_declare_their_metrics_by_registry_name():
    """Every metric a task reports is a registry entry, and the task's spec is that entry's (one description)."""
    from bench.metrics.registry import metrics
    from bench.tasks import TASKS

    for task in TASKS.values():
        for spec in task.metrics:
            assert spec == metrics.get(spec.name).spec, (task.name, spec.name)
    names = [n for n in metrics]
    assert len(names) == len(set(names)) and "mota" in names and "clear_mota" in names
    assert metrics.get("mota").unit == "%" and metrics.get("clear_mota").unit == "fraction"   # one meaning per name
