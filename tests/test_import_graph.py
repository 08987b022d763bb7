"""The import graph of ``plato_lerobot/`` has no cycles.

An ``ast`` walk over every module of the package collects its imports of package modules, at
module level and inside functions alike (a lazy import still ties two modules together), and
the test fails on any cycle, naming it. ``from package import name`` counts as importing the
submodule ``package.name`` when there is one, else the package itself. Only explicit imports
count: Python's implicit import of a module's parent packages is not an edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

from helpers import REPO

PACKAGE = "plato_lerobot"
ROOT = REPO / PACKAGE


def module_files() -> dict[str, Path]:
    modules = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Package modules that ``module`` imports anywhere in its source."""
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative import
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            names = [
                f"{target}.{alias.name}" if f"{target}.{alias.name}" in modules else target for alias in node.names
            ]
        else:
            continue
        for name in names:
            while name and name not in modules:  # ``import a.b.c`` of a non-module attribute: its module
                name = name.rpartition(".")[0]
            if name and name != module:
                found.add(name)
    return found


def import_graph() -> dict[str, set[str]]:
    modules = module_files()
    return {module: imports_of(module, path, modules) for module, path in modules.items()}


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component with more than one module (Tarjan)."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph.get(node, ())):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                other = stack.pop()
                on_stack.discard(other)
                component.append(other)
                if other == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


def test_the_graph_sees_module_and_function_level_imports():
    graph = import_graph()
    assert "plato_lerobot.worlds.registry" in graph["plato_lerobot.worlds"]  # module level, absolute
    assert "plato_lerobot.play.demonstrator" in graph["plato_lerobot.datasets.record_sources"]  # inside a function
    assert "plato_lerobot.features" in graph["plato_lerobot.worlds.base"]  # ``from plato_lerobot import features``


def test_a_cycle_is_found():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycles(graph) == [["a", "b", "c"]]


def test_no_import_cycles_in_the_package():
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles in plato_lerobot/: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_primitives_never_import_an_env():
    graph = import_graph()
    envs = {module for module in graph if module.endswith(".env")} | {"plato_lerobot.worlds.panda.tabletop"}
    assert len(envs) == 6, envs
    for module in [module for module in graph if module.endswith("primitives")]:
        assert not graph[module] & envs, (module, graph[module] & envs)
