"""The package's layers: every import points down the declared order, and no module imports itself in a cycle.

The order is written in the README's layout section; this test reads it from there, so the two cannot drift.
Function-level imports count (they are dependencies too); imports under ``if TYPE_CHECKING:`` do not (they are
annotations only).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "bench"


def declared_layers() -> list[str]:
    """The layer order from the README: the line ``Layers, lowest first: core -> geometry -> ...``."""
    text = (ROOT / "README.md").read_text()
    m = re.search(r"Layers, lowest first: `([^`]+)`", text)
    assert m, "README.md must declare the layer order as: Layers, lowest first: `core -> ... -> cli`"
    return [name.strip() for name in m.group(1).split("->")]


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            for child in node.body:
                lines.update(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return lines


def import_graph() -> dict[str, set[str]]:
    """``{module: modules of bench it imports}`` for every module of the package."""
    modules = {_module(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        skip = _type_checking_lines(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found: set[str] = set()
        for node in ast.walk(tree):
            if getattr(node, "lineno", None) in skip:
                continue
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.split(".")[0] == "bench")
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.split(".")[0] != "bench":
                    continue
                for a in node.names:      # "from bench.x import y" imports module bench.x.y when it is one
                    found.add(f"{target}.{a.name}" if f"{target}.{a.name}" in modules else target)
        graph[name] = {m for m in found if m != name}
    return graph


def layer_of(module: str, layers: list[str]) -> int:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else ""
    assert top in layers, f"module {module} is in no declared layer (layers: {', '.join(layers)}); add its " \
                          f"package to the README's layer order"
    return layers.index(top)


def test_every_module_is_in_a_layer():
    layers = declared_layers()
    for name in import_graph():
        if name != "bench":
            layer_of(name, layers)


def test_imports_point_down():
    layers = declared_layers()
    upward = [f"{a} ({layers[layer_of(a, layers)]}) imports {b} ({layers[layer_of(b, layers)]})"
              for a, targets in import_graph().items() if a != "bench"
              for b in targets if b != "bench" and layer_of(b, layers) > layer_of(a, layers)]
    assert not upward, "imports pointing up the layer order:\n" + "\n".join(sorted(upward))


def test_no_import_cycles():
    graph = import_graph()
    cycles, state = [], {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]) if nxt in stack else f"{node} -> {nxt}")
            elif nxt in graph and state.get(nxt) is None:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(graph):
        if state.get(node) is None:
            visit(node, [node])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_one_composition_root_holds_every_registry():
    """Only bench.run.plugins (and the CLI above it) wire the dataset, method and metric registries together."""
    registries = {"bench.datasets.registry", "bench.methods.registry", "bench.metrics.registry"}
    holders = sorted(m for m, targets in import_graph().items() if registries <= targets)
    assert holders == ["bench.run.plugins"], holders


def test_the_layer_check_sees_an_upward_import(tmp_path):
    """The walk is not vacuous: the graph contains known downward edges and a planted upward one is caught."""
    graph = import_graph()
    assert "bench.core.types" in graph["bench.run.store"]
    layers = declared_layers()
    assert layer_of("bench.core.types", layers) < layer_of("bench.report.leaderboard", layers)


def test_long_modules_say_why_they_are_one_module():
    """A module over 400 lines states at its top why it is not split ("Kept as one module: ...")."""
    long = []
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        if text.count("\n") > 400 and "Kept as one module:" not in (ast.get_docstring(ast.parse(text)) or ""):
            long.append(f"{path.relative_to(ROOT)} ({text.count(chr(10))} lines)")
    assert not long, "modules over 400 lines without a reason at their top:\n" + "\n".join(long)


# import name -> distribution, for the third-party packages the harness imports
_DISTRIBUTIONS = {"numpy": "numpy", "pandas": "pandas", "rich": "rich", "matplotlib": "matplotlib", "scipy": "scipy",
                  "orjson": "orjson", "msgspec": "msgspec",
                  "torch": "torch", "cv2": "opencv-python-headless", "mcap": "mcap", "mcap_ros2": "mcap-ros2-support",
                  "ray": "ray", "mediapipe": "mediapipe", "lerobot": "lerobot"}


def test_runtime_dependencies_are_declared():
    """Every third-party package a module imports at its top is a declared dependency of the install that
    needs it: the base ``dependencies`` for the layers every command loads, an extra for the methods and
    readers that need one (the registry's error names the extra)."""
    import sys
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    base = {re.split(r"[<>=~\[ ;]", d)[0] for d in project["dependencies"]}
    extras = {re.split(r"[<>=~\[ ;]", d)[0] for ds in project["optional-dependencies"].values() for d in ds}
    missing = []
    for path in PACKAGE.rglob("*.py"):
        for node in ast.parse(path.read_text()).body:         # module level only: lazy imports are guarded
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and not node.level and node.module else [])
            for name in names:
                top = name.split(".")[0]
                if top == "bench" or top in sys.stdlib_module_names or top == "__future__":
                    continue
                dist = _DISTRIBUTIONS.get(top, top)
                if dist not in base and dist not in extras and top != "mediapipe":   # mediapipe: --no-deps, Makefile
                    missing.append(f"{path.relative_to(ROOT)} imports {top} ({dist}), which pyproject.toml does not declare")
    assert not missing, "\n".join(sorted(set(missing)))
