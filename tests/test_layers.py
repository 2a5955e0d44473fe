"""The package's layers import downwards only, and no module imports itself through others.

Layers, bottom up: foundation -> environments -> agents -> hiqarl (experiment layer, with the
tables and plots read from stored results) -> launchers. A launcher imports no other launcher.
Read from the source with ``ast``
(imports inside functions included), so nothing is executed.
"""
import ast
from pathlib import Path

import pytest

from foundation.paths import REPO_ROOT

LAYERS = {"foundation": 0, "environments": 1, "agents": 2, "hiqarl": 3, "launchers": 4}


def project_modules() -> dict[str, Path]:
    out = {}
    for package in LAYERS:
        for path in sorted((REPO_ROOT / package).rglob("*.py")):
            parts = path.relative_to(REPO_ROOT).with_suffix("").parts
            out[".".join(p for p in parts if p != "__init__") or package] = path
    return out


def imports_of(path: Path) -> set[str]:
    """The project modules (dotted names) that ``path`` imports."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return {name for name in found if name.split(".")[0] in LAYERS}


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: {m for m in imports_of(path) if m in modules and m != name}
            for name, path in modules.items()}


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for module, targets in graph.items():
        layer, package = LAYERS[module.split(".")[0]], module.split(".")[0]
        for target in targets:
            target_package = target.split(".")[0]
            if LAYERS[target_package] > layer or (
                    LAYERS[target_package] == layer and target_package != package) or (
                    package == "launchers" and target_package == "launchers"):
                bad.append(f"{module} -> {target}")
    return sorted(bad)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle found by a depth-first search (one per back edge)."""
    found, state, stack = [], {}, []

    def visit(node: str) -> None:
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                found.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return found


def test_layers_import_downwards_only(graph):
    assert upward_imports(graph) == []


def test_no_import_cycle(graph):
    assert cycles(graph) == []


def test_foundation_imports_nothing_of_the_project(graph):
    assert {t for m, ts in graph.items() if m.startswith("foundation") for t in ts
            if not t.startswith("foundation")} == set()


def test_the_checks_find_what_they_look_for():
    """The checkers on a hand-made graph: one upward import, one launcher-to-launcher import
    and one two-module cycle."""
    fake = {"environments.a": {"hiqarl.b"}, "hiqarl.b": {"environments.a"},
            "launchers.x": {"launchers.y", "hiqarl.b"}, "launchers.y": set(),
            "agents.c": {"foundation.d"}, "foundation.d": set()}
    assert upward_imports(fake) == ["environments.a -> hiqarl.b", "launchers.x -> launchers.y"]
    assert cycles(fake) == [["environments.a", "hiqarl.b", "environments.a"]]
