"""The import graph of ``resilient`` (issue 22): two halves, no circle, one home per name.

Read from the sources with :mod:`ast`; nothing is imported or run. Every
import counts, at module level or inside a function (a lazy import is still
an edge), except those under ``if TYPE_CHECKING:``.

* ``resilient.method`` (what a bundle ships to the testbed) imports from
  nothing outside itself but the standard library, the testbed's packages,
  filterpy and the official V2 modules of ``rps`` (the testbed's own; only
  ``plant_maps.robotarium_maps`` imports them, inside the function).
* The graph of modules has no cycle.
* No module forwards another's names: no ``__all__`` lists an imported name,
  package ``__init__`` files import nothing of the project, and no module
  answers names through a module-level ``__getattr__``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

from resilient.check import testbed
from resilient.check.testbed import SHIPPED

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "resilient"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _type_checking_nodes(tree: ast.Module) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            skip.update(id(n) for st in node.body for n in ast.walk(st))
    return skip


def imports_of(name: str) -> list[tuple[int, str]]:
    """``(line, absolute module)`` of every import in module ``name`` (a ``from X import y`` of a module is ``X.y``)."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    skip = _type_checking_nodes(tree)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module == "__future__":
                continue
            for a in node.names:
                sub = f"{module}.{a.name}"
                out.append((node.lineno, sub if sub in MODULES else module))
    return out


def _graph() -> dict[str, set[str]]:
    return {m: {d for _, d in imports_of(m) if d in MODULES and d != m} for m in MODULES}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every cycle a depth-first search meets (each as ``[a, b, ..., a]``)."""
    state: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(u: str) -> None:
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                found.append(stack[stack.index(v):] + [v])
            elif v not in state:
                visit(v)
        stack.pop()
        state[u] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    return found


def test_the_cycle_finder_finds_a_circle() -> None:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_import_graph_has_no_circle() -> None:
    assert cycles(_graph()) == []


SHIPPED_MODULES = sorted(m for m in MODULES if m == SHIPPED or m.startswith(SHIPPED + "."))


@pytest.mark.parametrize("name", SHIPPED_MODULES)
def test_the_method_imports_nothing_from_the_host_half(name: str) -> None:
    allowed = set(sys.stdlib_module_names) | set(testbed.testbed_import_names()) | {"filterpy"}
    bad = []
    for line, module in imports_of(name):
        top = module.split(".")[0]
        inside = module == "resilient" or module == SHIPPED or module.startswith(SHIPPED + ".")
        if top == "rps":
            if module not in testbed.RPS_V2_MODULES:
                bad.append(f"line {line}: {module} (not a module of the testbed's rps)")
        elif (top == "resilient" and not inside) or (top != "resilient" and top not in allowed):
            bad.append(f"line {line}: {module}")
    assert not bad, f"{name} reaches outside what the testbed runs: {bad}"


def _defined(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name))
    return names


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_forwards_names(name: str) -> None:
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    defined = _defined(tree)
    exported: list[str] = []
    for node in tree.body:
        if isinstance(node, (ast.Assign, ast.AnnAssign)) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in ([node.target] if isinstance(node, ast.AnnAssign)
                                                                   else node.targets)
        ):
            exported = list(ast.literal_eval(node.value)) if node.value is not None else []
    assert not [n for n in exported if n not in defined], f"{name}: __all__ lists names it does not define"
    assert "__getattr__" not in defined, f"{name}: a module-level __getattr__ answers names of other modules"
    if path.name == "__init__.py":
        project = [m for _, m in imports_of(name) if m.split(".")[0] == "resilient"]
        assert not project, f"{name}: a package __init__ imports {project} (re-exports give a name two homes)"


def test_the_forwarding_checks_see_a_forwarding_module(tmp_path: Path) -> None:
    # A negative control of the parsing above: a re-export is an exported name that is not defined.
    tree = ast.parse("from .a import X\n__all__ = ['X', 'y']\ny = 1\n")
    assert {"y", "__all__"} == _defined(tree)
