"""The layout shows the architecture: no import cycle inside sim (lazy imports included), kernels import only
kernels, the input layer (config, steppers) imports no model, kernel or simulator code, and nothing below the
reports imports a report or the command lines."""

import ast
from pathlib import Path

import sim

ROOT = Path(sim.__file__).parent


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(tree):
    """Import nodes of a module, lazy ones included, type-checking-only ones not."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            continue
        if isinstance(node, ast.ImportFrom):
            yield node
        yield from _imports(node)


def _graph() -> dict[str, set[str]]:
    mods = {_module(p): p for p in ROOT.rglob("*.py")}
    graph = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        deps = set()
        for node in _imports(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                for alias in node.names:  # `from . import layout` names a module
                    if f"{target}.{alias.name}" in mods:
                        deps.add(f"{target}.{alias.name}")
                if target in mods:
                    deps.add(target)
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sim"):
                deps.add(node.module)
        graph[name] = {d for d in deps if d != name}
    return graph


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for dep in graph.get(node, ()):
            if dep.endswith("__init__") or dep == "sim":
                continue
            if state.get(dep) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*stack, dep]))
            if dep not in state:
                visit(dep, [*stack, dep])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [node])


def test_layers():
    graph = _graph()
    for name, deps in graph.items():
        layer = name.split(".")[1] if "." in name else ""
        for dep in deps:
            if layer == "kernels":
                assert dep.startswith("sim.kernels"), (name, dep)
            if layer in ("config", "steppers"):
                assert dep.split(".")[1] in ("config", "steppers", "errors"), (name, dep)
            if layer in ("config", "steppers", "kernels", "model") or name in ("sim.simulator", "sim.results"):
                assert not dep.startswith(("sim.reports", "sim.cli", "sim.bench", "sim.viz")), (name, dep)
            if layer in ("reports", "viz"):
                assert not dep.startswith(("sim.cli", "sim.bench")), (name, dep)
