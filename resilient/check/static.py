"""Static pre-flight check of a Robotarium script: reads the source, runs nothing.

Part of :mod:`resilient.check` (the report is :mod:`resilient.check.preflight`): imports the
testbed cannot satisfy, V1 names and positional ``Robotarium(...)`` arguments,
a missing ``debug()``, a robot count outside 1-20 known statically, reading
standard input. Each result is a :class:`Finding`, named, with a severity and
a place (file, line).
"""

from __future__ import annotations

import ast
import dataclasses
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .testbed import (
    BUNDLE_MODULES_NAME,
    RPS_V2_MODULES,
    TESTBED_MAX_ROBOTS,
    guarded_lines,
    is_shipped,
    module_level_nodes,
    testbed_import_names,
    type_checking_lines,
)

__all__ = ["Finding", "V1_NAMES", "static_findings", "sorted_findings"]

#: V1 name -> V2 replacement (``robotarium-api.md``, table "V1 names").
V1_NAMES: dict[str, str] = {
    "call_at_scripts_end": "r.debug()",
    "create_single_integrator_barrier_certificate": "create_si_barrier_certificate",
    "create_single_integrator_barrier_certificate_with_boundary": "create_si_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate": "create_uni_barrier_certificate",
    "create_unicycle_barrier_certificate_with_boundary": "create_uni_barrier_certificate_with_boundary",
    "create_uni_to_si_dynamics": "create_uni_to_si_mapping",
    "create_clf_unicycle_position_controller": "create_uni_position_controller (a different law)",
    "create_clf_unicycle_pose_controller": "create_pose_controller_clf",
    "create_hybrid_unicycle_pose_controller": "create_pose_controller_hybrid",
    "generate_initial_conditions": "generate_random_poses",
    "at_pose": "create_at_pose(...)",
    "at_position": "create_at_position(...)",
    "cycle_GL": "cycleGL",
    "determine_marker_size": "(no replacement; use determine_font_size for text)",
}

_NOT_ON_TESTBED_HINTS = {
    "cvxpy": "cvxpy is not on the testbed: use the barrier certificates of rps.utilities, or cvxopt/scipy",
    "filterpy": "filterpy is not on the testbed: `resilient bundle` embeds the parts of it that resilient uses",
    "resilient": "resilient is not on the testbed: upload the single file written by `resilient bundle SCRIPT -o DIR`",
}


@dataclasses.dataclass(frozen=True)
class Finding:
    """One result of the check.

    Attributes
    ----------
    code : str
        Kind of finding, e.g. ``"import-not-on-testbed"``, ``"v1-name"``,
        ``"missing-debug"``, ``"robot-count"``, ``"collision"``.
    severity : str
        ``"error"`` (blocks submission), ``"warning"`` or ``"info"``.
    message : str
        What was found and what to do.
    file : str
        The file it is in (the script or a companion module).
    line : int or None
        1-based line number, ``None`` when the finding has no place in the source.
    """

    code: str
    severity: str
    message: str
    file: str
    line: int | None = None

    def __post_init__(self) -> None:
        if self.severity not in ("error", "warning", "info"):
            raise ValueError(f"severity: expected 'error', 'warning' or 'info', got {self.severity!r}")

    def format(self) -> str:
        """``file:line: severity [code] message`` (the form compilers and editors understand)."""
        where = f"{self.file}:{self.line}" if self.line is not None else self.file
        return f"{where}: {self.severity} [{self.code}] {self.message}"


# ----------------------------------------------------------------------------- AST helpers


def _imports(tree: ast.AST) -> Iterable[tuple[str, int, int, list[str]]]:
    """Yield ``(module, level, line, names)`` for every import, including ``importlib.import_module("x")``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, 0, node.lineno, []
        elif isinstance(node, ast.ImportFrom):
            yield node.module or "", node.level, node.lineno, [a.name for a in node.names]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            f = node.func
            dyn = (isinstance(f, ast.Attribute) and f.attr == "import_module") or (
                isinstance(f, ast.Name) and f.id in ("__import__", "import_module")
            )
            if dyn and isinstance(node.args[0].value, str) and not node.args[0].value.startswith("."):
                yield node.args[0].value, 0, node.lineno, []


def _bundle_modules(tree: ast.Module) -> dict[str, str] | None:
    """Embedded ``{module name: source}`` of a file written by ``resilient bundle``, or None."""
    for node in tree.body:
        if (
            isinstance(node, ast.Assign)
            and len(node.targets) == 1
            and isinstance(node.targets[0], ast.Name)
            and node.targets[0].id == BUNDLE_MODULES_NAME
        ):
            try:
                value = ast.literal_eval(node.value)
            except ValueError:
                return None
            if isinstance(value, dict):
                # Values are (is_package, filename, "\n" + source) tuples; keep the source (the
                # leading newline is there for readability, so line numbers match the module's own).
                return {
                    str(k): v[-1][1:] if v[-1].startswith("\n") else v[-1]
                    for k, v in value.items()
                    if isinstance(v, tuple) and isinstance(v[-1], str)
                }
    return None


def _module_constants(tree: ast.Module) -> dict[str, Any]:
    """Module-level ``NAME = <constant expression>`` values, evaluated where possible."""
    env: dict[str, Any] = {}
    for node in tree.body:
        targets: list[ast.expr] = []
        value = None
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets, value = [node.target], node.value
        for t in targets:
            if isinstance(t, ast.Name):
                v = _static_value(value, env)
                if v is _UNKNOWN:
                    env.pop(t.id, None)
                else:
                    env[t.id] = v
    return env


_UNKNOWN = object()


def _static_value(node: ast.expr | None, env: Mapping[str, Any]) -> Any:
    """Value of a constant expression (literals, known names, + - * // %, len(), np.array(...)), else _UNKNOWN."""
    if node is None:
        return _UNKNOWN
    try:
        return ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        pass
    if isinstance(node, ast.Name):
        return env.get(node.id, _UNKNOWN)
    if isinstance(node, ast.BinOp):
        a, b = _static_value(node.left, env), _static_value(node.right, env)
        if isinstance(a, int) and isinstance(b, int) and not isinstance(a, bool) and not isinstance(b, bool):
            ops = {ast.Add: int.__add__, ast.Sub: int.__sub__, ast.Mult: int.__mul__, ast.FloorDiv: int.__floordiv__}
            op = ops.get(type(node.op))
            if op is not None and not (isinstance(node.op, ast.FloorDiv) and b == 0):
                return op(a, b)
        return _UNKNOWN
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        v = _static_value(node.operand, env)
        return -v if isinstance(v, int) and not isinstance(v, bool) else _UNKNOWN
    if isinstance(node, ast.Call) and len(node.args) == 1 and not node.keywords:
        f = node.func
        name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
        arg = _static_value(node.args[0], env)
        if name == "len" and isinstance(arg, (list, tuple)):
            return len(arg)
        if name in ("array", "asarray") and isinstance(arg, (list, tuple)):
            return _Matrix(arg)
    return _UNKNOWN


class _Matrix:
    """A literal nested list seen through ``np.array(...)`` (only its shape is used)."""

    def __init__(self, rows: Sequence[Any]):
        self.rows = rows

    @property
    def columns(self) -> int | None:
        rows = self.rows
        if rows and all(isinstance(r, (list, tuple)) for r in rows):
            widths = {len(r) for r in rows}
            return widths.pop() if len(widths) == 1 else None
        return None


def _defined_names(tree: ast.AST) -> set[str]:
    """Names the script defines itself (assignments, defs, non-rps imports): not V1 uses."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, ast.ImportFrom) and not (node.module or "").startswith("rps"):
            names.update(a.asname or a.name for a in node.names)
    return names


def _is_robotarium_call(node: ast.AST) -> bool:
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    by_name = isinstance(f, ast.Name) and f.id == "Robotarium"
    return by_name or (isinstance(f, ast.Attribute) and f.attr == "Robotarium")


# ----------------------------------------------------------------------------- static check


def _sibling_module(folder: Path, name: str) -> Path | None:
    top = name.split(".")[0]
    for cand in (folder / f"{top}.py", folder / top / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _rps_findings(module: str, names: Sequence[str], severity: str, file: str, line: int) -> list[Finding]:
    """An import of ``rps``: only the V2 modules exist on the testbed."""
    if module not in RPS_V2_MODULES:
        layout = ", ".join(sorted(RPS_V2_MODULES))
        msg = f"{module} is not a module of the testbed's rps (V2 layout: {layout})"
        return [Finding("rps-module-not-on-testbed", severity, msg, file, line)]
    if module != "rps":
        return []
    bad = [n for n in names if f"rps.{n}" not in RPS_V2_MODULES and n != "*"]
    msg = "rps.{} is not a module of the testbed's rps"
    return [Finding("rps-module-not-on-testbed", severity, msg.format(n), file, line) for n in bad]


def _host_findings(module: str, names: Sequence[str], severity: str, file: str, line: int) -> list[Finding]:
    """An import of one of resilient's host tools: a bundle ships only the method (``resilient.method``)."""
    wanted = [f"{module}.{n}" for n in names if n != "*"] if module == "resilient" else [module]
    host = [m for m in wanted if m != "resilient.__version__" and not is_shipped(m)]
    msg = (
        "{} is one of resilient's host tools, which no bundle carries (a bundle ships resilient.method): "
        "a script imports what it runs from resilient.method"
    )
    return [Finding("host-module", severity, msg.format(m), file, line) for m in host]


def _missing_finding(top: str, severity: str, nested: bool, file: str, line: int) -> Finding:
    """An import the testbed cannot satisfy and that does not travel with the script."""
    default = f"{top} is not in the testbed's package list and does not travel with the script"
    hint = _NOT_ON_TESTBED_HINTS.get(top, default)
    code = "needs-bundle" if top == "resilient" else "import-not-on-testbed"
    if nested:
        hint += " (imported inside a function of an embedded module: fails only if that function runs)"
    elif severity == "warning":
        hint += " (guarded by try/except ImportError: the script must work without it)"
    return Finding(code, severity, hint, file, line)


@dataclasses.dataclass(frozen=True)
class _Scope:
    """What the import check of one file knows: where it is, what travels and what the testbed has."""

    file: str
    folder: Path
    travelling: Mapping[str, str]
    libraries: frozenset[str]
    seen: set[Path]


def _companion_findings(scope: _Scope, module: str, top: str, line: int) -> list[Finding] | None:
    """A module beside the script (must be uploaded with it; checked in turn), or None if there is none."""
    sibling = _sibling_module(scope.folder, module)
    if sibling is None or top == "resilient":
        return None
    msg = (
        f"imports {top} from {sibling.name}, which must be uploaded with the main file "
        "(or use `resilient bundle` to make one file)"
    )
    findings = [Finding("companion-module", "info", msg, scope.file, line)]
    sub = sibling.resolve()
    if sub not in scope.seen:
        scope.seen.add(sub)
        findings.extend(_static_file(sibling, scope.travelling, scope.libraries, scope.seen, is_main=False))
    return findings


def _classify_imports(
    tree: ast.Module,
    file: str,
    folder: Path,
    travelling: Mapping[str, str],
    libraries: frozenset[str],
    seen: set[Path],
    is_main: bool,
    lenient_nested: bool = False,
) -> list[Finding]:
    """Findings of the imports of one file, checked in the order a reader checks them."""
    scope = _Scope(file, folder, travelling, libraries, seen)
    findings: list[Finding] = []
    guarded = guarded_lines(tree)
    skip = type_checking_lines(tree)
    top_ids = module_level_nodes(tree)
    imports = (ast.Import, ast.ImportFrom)
    module_level = {n.lineno for n in ast.walk(tree) if id(n) in top_ids and isinstance(n, imports)}
    stdlib = set(sys.stdlib_module_names)
    for module, level, line, names in _imports(tree):
        if line in skip:
            continue
        nested = lenient_nested and line not in module_level
        severity = "warning" if line in guarded or nested else "error"
        if level:
            if is_main:
                msg = "relative import in a main file (it is not inside a package)"
                findings.append(Finding("relative-import", "error", msg, file, line))
            continue
        top = module.split(".")[0]
        if not top or top == "__future__" or top in stdlib:
            continue
        if top == "rps":
            findings.extend(_rps_findings(module, names, severity, file, line))
            continue
        if top == "resilient":
            findings.extend(_host_findings(module, names, severity, file, line))
        if module in travelling or top in travelling or top in libraries:
            continue
        companion = _companion_findings(scope, module, top, line)
        if companion is not None:
            findings.extend(companion)
            continue
        findings.append(_missing_finding(top, severity, nested, file, line))
    return findings


def _v1_findings(tree: ast.Module, file: str) -> list[Finding]:
    findings: list[Finding] = []
    defined = _defined_names(tree)
    reported: set[tuple[int, str]] = set()

    def add(name: str, line: int) -> None:
        if (line, name) not in reported:
            reported.add((line, name))
            findings.append(
                Finding(
                    "v1-name",
                    "error",
                    f"V1 name {name}: it does not run on the testbed; use {V1_NAMES[name]}",
                    file,
                    line,
                )
            )

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("rps"):
            for a in node.names:
                if a.name in V1_NAMES:
                    add(a.name, node.lineno)
        elif isinstance(node, ast.Attribute) and node.attr in V1_NAMES:
            add(node.attr, node.lineno)
        elif (
            isinstance(node, ast.Name)
            and isinstance(node.ctx, ast.Load)
            and node.id in V1_NAMES
            and node.id not in defined
        ):
            add(node.id, node.lineno)
        if isinstance(node, ast.Call) and _is_robotarium_call(node) and node.args:
            findings.append(
                Finding(
                    "v1-positional",
                    "error",
                    "Robotarium(...) with positional arguments is the V1 form; V2 takes keyword arguments "
                    "(number_of_robots=..., show_figure=..., initial_conditions=..., sim_in_real_time=...)",
                    file,
                    node.lineno,
                )
            )
    return findings


def _robot_count_findings(tree: ast.Module, file: str) -> list[Finding]:
    findings: list[Finding] = []
    env = _module_constants(tree)
    for node in ast.walk(tree):
        if not _is_robotarium_call(node):
            continue
        assert isinstance(node, ast.Call)
        kw = {k.arg: k.value for k in node.keywords if k.arg}
        count_node = kw.get("number_of_robots", node.args[0] if node.args else None)
        n = _static_value(count_node, env) if count_node is not None else -1
        if n == -1 or n is _UNKNOWN:
            ic = kw.get("initial_conditions", node.args[3] if len(node.args) > 3 else None)
            m = _static_value(ic, env) if ic is not None else _UNKNOWN
            n = m.columns if isinstance(m, _Matrix) and m.columns else _UNKNOWN
        if isinstance(n, int) and not isinstance(n, bool) and not 1 <= n <= TESTBED_MAX_ROBOTS:
            extra = " (the testbed's own simulator also fails above 22)" if n > 22 else ""
            findings.append(
                Finding(
                    "robot-count",
                    "error",
                    f"{n} robots: the testbed runs 1 to {TESTBED_MAX_ROBOTS}{extra}",
                    file,
                    node.lineno,
                )
            )
    return findings


def _debug_findings(tree: ast.Module, file: str) -> list[Finding]:
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)]
    # r.debug() takes no arguments; logging's debug(msg) is not it.
    if any(c.func.attr == "debug" and not c.args and not c.keywords for c in calls):  # type: ignore[attr-defined]
        return []
    ctor = next((n.lineno for n in ast.walk(tree) if isinstance(n, ast.Call) and _is_robotarium_call(n)), None)
    return [
        Finding(
            "missing-debug",
            "error",
            "no r.debug() call: the testbed's scripts must end with r.debug()",
            file,
            ctor,
        )
    ]


def _misc_findings(tree: ast.Module, file: str) -> list[Finding]:
    findings = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "input":
            findings.append(
                Finding("reads-stdin", "error", "input(): the testbed has no standard input", file, node.lineno)
            )
    if not any(_is_robotarium_call(n) for n in ast.walk(tree)):
        findings.append(Finding("no-robotarium", "warning", "no Robotarium(...) is created in this file", file, None))
    return findings


def _static_file(
    path: Path, travelling: Mapping[str, str], libraries: frozenset[str], seen: set[Path], *, is_main: bool
) -> list[Finding]:
    file = str(path)
    try:
        source = path.read_text(encoding="utf-8")
        tree = ast.parse(source, filename=file)
    except SyntaxError as exc:
        return [Finding("syntax-error", "error", f"does not parse: {exc.msg}", file, exc.lineno)]
    except (OSError, UnicodeDecodeError) as exc:
        return [Finding("unreadable", "error", f"cannot read: {exc}", file, None)]
    return _static_tree(tree, file, path.parent, travelling, libraries, seen, is_main=is_main)


def _static_tree(
    tree: ast.Module,
    file: str,
    folder: Path,
    travelling: Mapping[str, str],
    libraries: frozenset[str],
    seen: set[Path],
    *,
    is_main: bool,
) -> list[Finding]:
    embedded = _bundle_modules(tree) if is_main else None
    travel = dict(travelling)
    findings: list[Finding] = []
    if embedded:
        travel.update(embedded)
        for name, source in sorted(embedded.items()):
            try:
                sub = ast.parse(source, filename=f"{file}::{name}")
            except SyntaxError as exc:
                findings.append(
                    Finding("syntax-error", "error", f"embedded module {name} does not parse: {exc.msg}", file, None)
                )
                continue
            findings += _classify_imports(
                sub, f"{file}::{name}", folder, travel, libraries, seen, is_main=False, lenient_nested=True
            )
    findings += _classify_imports(tree, file, folder, travel, libraries, seen, is_main=is_main)
    findings += _v1_findings(tree, file)
    if is_main:
        findings += _robot_count_findings(tree, file)
        findings += _debug_findings(tree, file)
        findings += _misc_findings(tree, file)
    return findings


def static_findings(
    script: str | os.PathLike[str],
    *,
    travelling: Sequence[str] = (),
    libraries_file: str | os.PathLike[str] | None = None,
) -> list[Finding]:
    """Static findings on ``script`` and on the companion modules it imports.

    Parameters
    ----------
    script : path-like
        The main file.
    travelling : sequence of str
        Extra module names that will be uploaded with the script (besides
        its sibling files, which are found and checked automatically).
    libraries_file : path-like, optional
        A ``libraries.txt`` to check against instead of the shipped copy.
    """
    path = Path(script)
    if not path.is_file():
        raise FileNotFoundError(f"script: no such file {path}")
    libraries = testbed_import_names(str(libraries_file) if libraries_file else None)
    seen = {path.resolve()}
    findings = _static_file(path, {m: "" for m in travelling}, libraries, seen, is_main=True)
    return sorted_findings(findings)


def sorted_findings(findings: Iterable[Finding]) -> list[Finding]:
    """Findings in report order: by file, line, then code."""
    return sorted(findings, key=lambda f: (f.file, f.line if f.line is not None else 0, f.code))
