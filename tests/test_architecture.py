"""The layout rules of the house (DESIGN.md, issue 14): dependencies point one way, no import
circles, `physics/` imports nothing of the package, only `steps/` and the CLI (and the lazy
Python API) reach the workflow runner, no module over 700 lines."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "uavuq_bayes"
MODULES = sorted(PACKAGE.rglob("*.py"))


def _name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The package modules a module imports, at any depth of its code."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("uavuq_bayes")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("uavuq_bayes"):
                found.add(node.module)
                found |= {f"{node.module}.{a.name}" for a in node.names}
    names = {_name(p) for p in MODULES}
    return {m for m in found if m in names}


GRAPH = {_name(p): _imports(p) for p in MODULES}


def test_physics_imports_nothing_of_the_package_but_physics():
    offending = {
        m: sorted(i for i in deps if not i.startswith("uavuq_bayes.physics"))
        for m, deps in GRAPH.items()
        if m.startswith("uavuq_bayes.physics")
    }
    assert {m: d for m, d in offending.items() if d} == {}


def test_only_steps_and_the_cli_import_the_workflow_runner():
    users = {m for m, deps in GRAPH.items() if "uavuq_bayes.workflow" in deps}
    assert all(m.startswith("uavuq_bayes.steps") or m == "uavuq_bayes.cli" for m in users), users


def test_the_package_has_no_import_circles():
    # Depth-first search for a back edge in the module import graph (package __init__ edges
    # to its own submodules excluded: a package re-exporting its parts is not a circle).
    def deps(m):
        return {d for d in GRAPH[m] if not d.startswith(m + ".") and d != m}

    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(m, path):
        state[m] = 1
        for d in deps(m):
            if state.get(d) == 1:
                cycle.extend(path[path.index(d) :] + [d])
                return True
            if state.get(d) is None and visit(d, path + [d]):
                return True
        state[m] = 2
        return False

    for m in GRAPH:
        if state.get(m) is None and visit(m, [m]):
            break
    assert cycle == []


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_is_over_700_lines(path):
    assert len(path.read_text().splitlines()) <= 700
