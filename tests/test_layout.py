"""The layout rules of the code (issue 12): no module calls another's private names; no module over 600 lines.

Read from the sources with :mod:`ast`; nothing is imported or run.

* A private name is one with a leading underscore that is not a dunder.
  Importing one from another module (``from .x import _name``), or reading
  one off a name an import bound (``x._name`` after ``import x`` or
  ``from . import x``, ``Robotarium._name`` after ``from ... import
  Robotarium``), is a finding. Private *modules* (``rps._checks``)
  are the package's own helpers: importing their public names is not.
* A module of ``resilient/`` or ``rps_shim/`` longer than 600 lines is a
  finding.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("resilient", "rps_shim")
#: Import name -> source folder.
_PROJECT = {"resilient": "resilient", "rps": "rps_shim"}
MAX_MODULE_LINES = 600

#: (module path, use as the checker describes it) -> why it is allowed (none today).
ALLOWED_PRIVATE: dict[tuple[str, str], str] = {}

#: Modules allowed over the limit for now, with the reason.
ALLOWED_LONG: dict[str, str] = {}


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _package_dir(module: str, level: int, path: Path) -> Path | None:
    """Folder of the project package ``module`` (relative to ``path`` when ``level``), None outside the project."""
    if level:
        base = path.parent
        for _ in range(level - 1):
            base = base.parent
        parts = module.split(".") if module else []
    else:
        top, *parts = module.split(".")
        if top not in _PROJECT:
            return None
        base = ROOT / _PROJECT[top]
    return base.joinpath(*parts)


def _is_submodule(package: Path, name: str) -> bool:
    return (package / f"{name}.py").is_file() or (package / name / "__init__.py").is_file()


def private_uses(path: Path) -> list[tuple[int, str]]:
    """``(line, description)`` of each use of another project module's private name in the file at ``path``.

    Only names of ``resilient`` and ``rps`` count (the standard library's ``argparse._SubParsersAction``
    or ``os._exit`` are theirs to document); a private submodule (``from rps import _checks``) is a module
    of the same package, not a private name of another module.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    imported: dict[str, Path | None] = {}  # name an import bound -> its package folder if it is a project module
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                top = a.name.split(".")[0]
                if top in _PROJECT:
                    target = a.name if a.asname else top
                    imported[a.asname or top] = _package_dir(target, 0, path)
        elif isinstance(node, ast.ImportFrom):
            package = _package_dir(node.module or "", node.level, path)
            if package is None:
                continue
            src = "." * node.level + (node.module or "")
            for a in node.names:
                module = _is_submodule(package, a.name)
                if _is_private(a.name) and not module:
                    found.append((node.lineno, f"from {src} import {a.name}"))
                imported[a.asname or a.name] = package / a.name if module else None
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _is_private(node.attr):
            base = node.value
            if isinstance(base, ast.Name) and base.id in imported:
                package = imported[base.id]
                if package is None or not _is_submodule(package, node.attr):
                    found.append((node.lineno, f"{base.id}.{node.attr}"))
    return sorted(found)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def test_the_checker_finds_what_it_should(tmp_path: Path) -> None:
    pkg = tmp_path / "resilient"
    pkg.mkdir()
    (pkg / "_helpers.py").write_text("")
    src = pkg / "m.py"
    src.write_text(
        "from .a import _hidden, shown\n"
        "from . import b, _helpers\n"
        "import numpy as np\n"
        "import os\n"
        "from ._helpers import check_int\n"
        "class C:\n"
        "    def f(self):\n"
        "        os._exit(0)\n"
        "        return self._own, b._kernel(), np._priv, shown._x, _helpers.check_int\n"
    )
    assert [d for _, d in private_uses(src)] == ["from .a import _hidden", "b._kernel", "shown._x"]


@pytest.mark.parametrize("path", _modules(), ids=_rel)
def test_no_module_uses_another_modules_private_names(path: Path) -> None:
    rel = _rel(path)
    uses = [(line, d) for line, d in private_uses(path) if (rel, d) not in ALLOWED_PRIVATE]
    assert not uses, "\n".join(f"{rel}:{line}: {d}" for line, d in uses)


@pytest.mark.parametrize("path", _modules(), ids=_rel)
def test_no_module_is_over_600_lines(path: Path) -> None:
    rel = _rel(path)
    n = len(path.read_text(encoding="utf-8").splitlines())
    if rel in ALLOWED_LONG:
        pytest.skip(f"{rel}: {n} lines, allowed for now ({ALLOWED_LONG[rel]})")
    assert n <= MAX_MODULE_LINES, f"{rel}: {n} lines (at most {MAX_MODULE_LINES})"


def test_the_allow_lists_name_what_exists() -> None:
    for rel in ALLOWED_LONG:
        assert (ROOT / rel).is_file(), rel
    for rel, use in ALLOWED_PRIVATE:
        assert use in {d for _, d in private_uses(ROOT / rel)}, f"{rel}: {use} is gone; drop it from ALLOWED_PRIVATE"


def test_setup_cfg_installs_every_package() -> None:
    # setup.cfg lists packages by hand: a subpackage missing there would be absent from a wheel.
    import configparser

    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    listed = set(cfg["options"]["packages"].split())
    found = set()
    for name, folder in _PROJECT.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            found.add(".".join((name, *init.parent.relative_to(ROOT / folder).parts)))
    assert found == listed


MAX_FUNCTION_LINES = 80


def long_functions(path: Path) -> list[tuple[int, str, int, bool]]:
    """``(line, name, length, has_reason)`` of each function over 80 lines (decorators to last line).

    A reason is a comment on the line just above the function (or its first decorator).
    """
    source = path.read_text(encoding="utf-8")
    lines = source.splitlines()
    out = []
    for node in ast.walk(ast.parse(source, filename=str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            start = min([d.lineno for d in node.decorator_list], default=node.lineno)
            length = (node.end_lineno or node.lineno) - start + 1
            if length > MAX_FUNCTION_LINES:
                above = lines[start - 2].strip() if start >= 2 else ""
                out.append((node.lineno, node.name, length, above.startswith("#")))
    return out


@pytest.mark.parametrize("path", _modules(), ids=_rel)
def test_a_function_over_80_lines_says_why_beside_it(path: Path) -> None:
    bare = [f"{name} (line {line}, {n} lines)" for line, name, n, reason in long_functions(path) if not reason]
    assert not bare, f"{_rel(path)}: functions over {MAX_FUNCTION_LINES} lines without a reason above: {bare}"


def test_the_function_length_check_finds_a_long_function(tmp_path: Path) -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(85))
    (tmp_path / "m.py").write_text(f"def f():\n{body}\n\n\n# Long: a reason\ndef g():\n{body}\n")
    assert [(name, reason) for _, name, _, reason in long_functions(tmp_path / "m.py")] == [("f", False), ("g", True)]
