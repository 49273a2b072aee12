"""The layout shows the architecture: no import cycle in sim, deploy_env or agents (lazy and type-checking-only
imports included); kernels import only kernels; config imports nothing of the simulator; the model is built from
config and kernel layouts; steppers own their kernels and read models; nothing below the reports imports a report
or the command lines."""

import ast
from pathlib import Path

import agents
import deploy_env
import sim

ROOTS = [Path(p.__file__).parent for p in (sim, deploy_env, agents)]
BASE = ROOTS[0].parent


def _module(path: Path) -> str:
    parts = list(path.relative_to(BASE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(tree):
    """Import nodes of a module: lazy ones and type-checking-only ones included."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node


def _graph() -> dict[str, set[str]]:
    mods = {_module(p): p for root in ROOTS for p in root.rglob("*.py")}
    tops = {root.name for root in ROOTS}
    graph = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        deps = set()
        for node in _imports(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.split(".")[0] in tops and a.name in mods}
                continue
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.split(".")[0] in tops:
                target = node.module
            else:
                continue
            for alias in node.names:  # `from . import layout` names a module
                if f"{target}.{alias.name}" in mods:
                    deps.add(f"{target}.{alias.name}")
            if target in mods:
                deps.add(target)
        graph[name] = {d for d in deps if d != name}
    return graph


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for dep in graph.get(node, ()):
            if dep in ("sim", "agents", "deploy_env"):  # the package front doors re-export; nothing inside uses them
                continue
            if state.get(dep) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*stack, dep]))
            if dep not in state:
                visit(dep, [*stack, dep])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [node])


ALLOWED = {  # room -> the rooms of sim it may import
    "kernels": {"kernels"},
    "config": {"config", "errors"},
    "model": {"model", "config", "kernels", "errors"},
    "steppers": {"steppers", "model", "config", "kernels", "errors", "batch"},
}


def test_layers():
    graph = _graph()
    for name, deps in graph.items():
        parts = name.split(".")
        if parts[0] != "sim":
            continue
        layer = parts[1] if len(parts) > 1 else ""
        for dep in deps:
            if layer in ALLOWED and dep.startswith("sim."):
                assert dep.split(".")[1] in ALLOWED[layer], (name, dep)
            if layer in ALLOWED or name in ("sim.simulator", "sim.results"):
                assert not dep.startswith(("sim.reports", "sim.cli", "sim.bench", "sim.viz")), (name, dep)
            if layer in ("reports", "viz"):
                assert not dep.startswith(("sim.cli", "sim.bench")), (name, dep)


def test_sim_imports_no_learning_stack():
    for path in ROOTS[0].rglob("*.py"):
        for node in _imports(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            for n in names:
                assert n.split(".")[0] not in ("gymnasium", "torch", "stable_baselines3", "deploy_env", "agents"), \
                    (path, n)
