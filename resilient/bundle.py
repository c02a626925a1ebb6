"""Make one self-contained, readable main file of a Robotarium script.

The testbed takes one main file (sub-folders may not survive the upload) and
has neither :mod:`resilient` nor filterpy. :func:`bundle_script` writes a file
that holds

1. a comment header saying what was embedded and from where;
2. the script's own leading docstring and ``from __future__`` imports, if
   any (Python requires them first);
3. ``_RESILIENT_BUNDLE_MODULES``: a dict literal ``{module name: (is_package,
   filename, source)}`` with the *source text* of the method,
   :mod:`resilient.method` - the whole subpackage, exactly, whenever the
   script imports from it: the folder is the bundle's boundary -, of the
   companion modules beside the script it imports, and of the parts of
   filterpy those use - plain string literals
   (raw strings where the text allows, so the code reads as written), no
   base64, no pickle;
4. a small import hook (:class:`importlib.abc.MetaPathFinder` + ``Loader``,
   about 30 lines) placed first on ``sys.meta_path`` that serves those
   modules from the dict, registers their text with :mod:`linecache` so
   tracebacks show the lines, and leaves every other import alone (numpy,
   scipy, matplotlib and the testbed's own ``rps``);
5. the rest of the script, unchanged: the original file is exactly parts 2
   and 5 put together (a test checks this).

Which modules are embedded (found by reading the sources, nothing executed):
imports at module level are followed and must be satisfiable on the testbed
(standard library, ``resilient/data/testbed_libraries.txt``, ``rps``, or
embedded), otherwise :class:`BundleError` names the import chain. The rest of
:mod:`resilient` (the host's tools: run, check, report, sweep, simulation,
design) never travels: a script that imports it at module level cannot be
bundled. Imports inside functions are followed when their target is
testbed-loadable and skipped (listed in the header) otherwise, e.g. an offline
design routine that needs cvxpy. Imports under ``if TYPE_CHECKING:`` are
ignored.

filterpy (*vendored*) is cut down to what is imported by name: for
``from filterpy.kalman import KalmanFilter`` the module that defines
``KalmanFilter`` (``filterpy/kalman/kalman_filter.py``) is embedded
verbatim, with the modules it imports in turn, and the package
``__init__`` files are replaced by generated ones that import just those
names, instead of pulling in every filter of the library. A plain
``import filterpy.kalman`` embeds the package's own ``__init__``.
filterpy is MIT-licensed; its copyright notice stays in each embedded file
and is repeated in the header.
"""

from __future__ import annotations

import ast
import dataclasses
import datetime as _dt
import importlib
import importlib.util
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from resilient.check.testbed import (
    BUNDLE_MODULES_NAME,
    RPS_V2_MODULES,
    SHIPPED,
    guarded_lines,
    is_shipped,
    module_level_nodes,
    testbed_import_names,
    type_checking_lines,
)

__all__ = [
    "shipped_modules",
    "BundleError",
    "BundleResult",
    "EmbeddedModule",
    "bundle_script",
    "bundle_text",
    "string_literal",
    "SCRIPT_MARKER",
]

#: The line after which the original script follows unchanged.
SCRIPT_MARKER = "# ===== original script (unchanged from here to the end of the file) ====="
_BOOT_MARKER = "# ===== bundle bootstrap: embedded modules and their importer ====="

_INTERNAL = ("resilient",)
_VENDORED = ("filterpy",)
_FILTERPY_NOTICE = "filterpy: Copyright 2015 Roger R Labbe Jr., MIT license (https://github.com/rlabbe/filterpy)"


class BundleError(RuntimeError):
    """The script cannot be bundled; the message names the import (and the chain that reached it)."""


@dataclasses.dataclass(frozen=True)
class EmbeddedModule:
    """One module inside a bundle.

    Attributes
    ----------
    name : str
        Import name (``resilient.method.team``).
    is_package : bool
        Whether it is a package (``__init__``).
    origin : str
        Where its source came from (a path, or ``"generated"`` for trimmed package inits).
    source : str
        Its source text.
    """

    name: str
    is_package: bool
    origin: str
    source: str


@dataclasses.dataclass(frozen=True)
class BundleResult:
    """What :func:`bundle_script` wrote.

    Attributes
    ----------
    path : pathlib.Path
        The bundled main file.
    modules : tuple of EmbeddedModule
        Embedded modules, in the file's order.
    skipped : tuple of str
        Function-level imports left out (their target needs a package the testbed lacks), as ``"module (reason)"``.
    """

    path: Path
    modules: tuple[EmbeddedModule, ...]
    skipped: tuple[str, ...]

    @property
    def size_bytes(self) -> int:
        """Size of the written file."""
        return self.path.stat().st_size


# ----------------------------------------------------------------------------- string literals


def string_literal(text: str) -> str:
    """Return a Python string literal whose value is ``"\\n" + text``, as readable as the text allows.

    A raw triple-quoted literal reproduces the text character for character
    (the usual case); texts a raw literal cannot hold (containing both kinds
    of triple quote, control characters such as a carriage return, or ending in a
    backslash/quote) get an
    escaped literal instead. The leading newline lets the embedded source start
    on its own line; the importer drops it.
    """
    controls = {c for c in text if (ord(c) < 32 and c not in "\n\t\x0c") or ord(c) == 127}
    for q in ("'''", '"""'):
        if q not in text and not controls and not text.endswith(("\\", q[0])):
            lit = "r" + q + "\n" + text + q
            if ast.literal_eval(lit) == "\n" + text:
                return lit
    q = "'''" if "'''" not in text else '"""'
    body = text.replace("\\", "\\\\")
    for c in sorted(controls):
        body = body.replace(c, f"\\x{ord(c):02x}")
    if q in body:
        body = body.replace(q[0], "\\" + q[0])
    if body.endswith(q[0]):
        body = body[:-1] + "\\" + q[0]
    lit = q + "\n" + body + q
    if ast.literal_eval(lit) != "\n" + text:  # pragma: no cover - a bug in the escaping above
        raise BundleError("string_literal: could not represent a module source as a literal")
    return lit


# ----------------------------------------------------------------------------- import graph


@dataclasses.dataclass
class _Import:
    module: str  # absolute module name
    names: tuple[str, ...]  # from-import names ("" for a plain import)
    strict: bool  # module level and not guarded: must be satisfiable
    line: int
    nested: bool = False  # inside a function or class body: runs only when called


def _resolve_relative(module: str | None, level: int, package: str) -> str:
    if level == 0:
        return module or ""
    parts = package.split(".") if package else []
    if level - 1 > len(parts):
        raise BundleError(f"relative import beyond the top package in {package!r}")
    base = parts[: len(parts) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _imports_of(source: str, filename: str, package: str) -> list[_Import]:
    tree = ast.parse(source, filename=filename)
    skip = type_checking_lines(tree)
    guarded = guarded_lines(tree)
    top_level = module_level_nodes(tree)
    out: list[_Import] = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.Import, ast.ImportFrom)) or node.lineno in skip:
            continue
        nested = id(node) not in top_level
        strict = not nested and node.lineno not in guarded
        if isinstance(node, ast.Import):
            for a in node.names:
                out.append(_Import(a.name, (), strict, node.lineno, nested))
        else:
            mod = _resolve_relative(node.module, node.level, package)
            if mod == "__future__":
                continue
            out.append(_Import(mod, tuple(a.name for a in node.names), strict, node.lineno, nested))
    return out


class _Graph:
    """Collects the modules to embed, starting from a script."""

    def __init__(self, script: Path, libraries: frozenset[str]):
        self.script = script
        self.folder = script.parent
        self.libraries = libraries
        self.stdlib = set(sys.stdlib_module_names)
        self.modules: dict[str, EmbeddedModule] = {}
        self.vendored_names: dict[str, set[str]] = {}  # vendored package -> names imported from it
        self.vendored_full: set[str] = set()  # vendored packages imported as modules: keep the real __init__
        self.skipped: list[str] = []

    # -- classification
    def _kind(self, module: str) -> str:
        top = module.split(".")[0]
        if top in _INTERNAL:
            return "internal" if is_shipped(module) else "host"
        if top in _VENDORED:
            return "vendored"
        if (self.folder / f"{top}.py").is_file() or (self.folder / top / "__init__.py").is_file():
            return "companion"
        if top == "rps":
            # The testbed's own rps: only the official V2 modules exist there.
            return "available" if module in RPS_V2_MODULES else "missing"
        if top in self.stdlib or top in self.libraries:
            return "available"
        return "missing"

    def _spec_source(self, module: str) -> tuple[str, bool, str]:
        """(origin path, is_package, source) of an internal, vendored or companion module."""
        if self._kind(module) == "companion":
            parts = module.split(".")
            base = self.folder.joinpath(*parts)
            for path, pkg in ((base.with_suffix(".py"), False), (base / "__init__.py", True)):
                if path.is_file():
                    return str(path), pkg, path.read_text(encoding="utf-8")
            raise BundleError(f"{module}: companion module not found beside {self.script.name}")
        try:
            spec = importlib.util.find_spec(module)
        except (ImportError, ValueError) as exc:
            raise BundleError(f"{module}: cannot locate it ({exc})") from None
        if spec is None or not spec.origin or not spec.origin.endswith(".py"):
            raise BundleError(f"{module}: no Python source found to embed")
        return spec.origin, spec.submodule_search_locations is not None, Path(spec.origin).read_text(encoding="utf-8")

    def _is_module(self, name: str) -> bool:
        kind = self._kind(name)
        if kind == "companion":
            base = self.folder.joinpath(*name.split("."))
            return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()
        try:
            return importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):
            return False

    # -- traversal
    def closure(self, source: str, filename: str, package: str, chain: tuple[str, ...]) -> dict[str, EmbeddedModule]:
        """Modules needed by ``source``; raises BundleError for strict imports the testbed cannot satisfy."""
        found: dict[str, EmbeddedModule] = {}
        self.modules = found  # trial walks of function-level imports skip what is already in
        self._walk(source, filename, package, chain, found)
        return found

    def add_shipped(self, found: dict[str, EmbeddedModule]) -> None:
        """Add every module of :data:`SHIPPED` (and what they import) to ``found``."""
        for name in shipped_modules():
            self._add_module(name, (SHIPPED,), found)

    def _add_module(self, name: str, chain: tuple[str, ...], found: dict[str, EmbeddedModule]) -> None:
        parts = name.split(".")
        for i in range(1, len(parts) + 1):
            sub = ".".join(parts[:i])
            if sub in found or sub in self.modules:
                continue
            kind = self._kind(sub)
            origin, is_pkg, src = self._spec_source(sub)
            if kind == "vendored" and is_pkg:
                # Trimmed later unless imported as a module; do not follow its __init__ now.
                found[sub] = EmbeddedModule(sub, True, origin, src)
                continue
            found[sub] = EmbeddedModule(sub, is_pkg, origin, src)
            pkg = sub if is_pkg else sub.rpartition(".")[0]
            self._walk(src, origin, pkg, chain + (sub,), found)

    def _walk(self, source, filename, package, chain, found) -> None:
        for imp in _imports_of(source, filename, package):
            kind = self._kind(imp.module)
            where = " <- ".join(reversed(chain)) or str(self.script)
            if kind == "available":
                continue
            if kind in ("missing", "host"):
                msg = f"{imp.module} (imported at {filename}:{imp.line}, reached from {where}) is not on the testbed"
                if kind == "host":
                    msg += f" (a host tool of resilient: only {SHIPPED} is shipped)"
                if imp.strict:
                    raise BundleError(msg)
                # Guarded or inside a function: the code runs without it unless that path is taken.
                self.skipped.append(
                    f"{imp.module} ({'function-level' if imp.nested else 'guarded'} import at "
                    f"{Path(filename).name}:{imp.line}: not on the testbed)"
                )
                continue
            if not imp.strict:
                # A function-level (or guarded) import: embed its target only if that is testbed-loadable.
                trial_found: dict[str, EmbeddedModule] = {}
                saved = ({k: set(v) for k, v in self.vendored_names.items()}, set(self.vendored_full))
                try:
                    self._follow(imp, chain, trial_found)
                except BundleError as exc:
                    self.vendored_names, self.vendored_full = saved
                    how = "function-level" if imp.nested else "guarded"
                    self.skipped.append(f"{imp.module} ({how} import at {Path(filename).name}:{imp.line}: {exc})")
                    continue
                found.update(trial_found)
                continue
            self._follow(imp, chain, found)

    def _follow(self, imp: _Import, chain: tuple[str, ...], into: dict[str, EmbeddedModule]) -> None:
        kind = self._kind(imp.module)
        targets = [imp.module]
        plain_names = []
        for n in imp.names:
            if n == "*":
                continue
            if self._is_module(f"{imp.module}.{n}"):
                targets.append(f"{imp.module}.{n}")
            else:
                plain_names.append(n)
        if kind == "vendored":
            if not imp.names:
                self.vendored_full.update(_parents(imp.module))
            elif "*" in imp.names:
                self.vendored_full.add(imp.module)
            for n in plain_names:
                self.vendored_names.setdefault(imp.module, set()).add(n)
                defining = _defining_module(imp.module, n)
                if defining == imp.module:
                    self.vendored_full.add(imp.module)  # defined in the package's own __init__: keep it whole
                targets.append(defining)
        for t in targets:
            self._add_module(t, chain, into)
            if kind == "vendored" and t in self.vendored_full:
                mod = into.get(t) or self.modules.get(t)
                if mod is not None and mod.is_package:
                    self._walk(mod.source, mod.origin, t, chain + (t,), into)


def shipped_modules() -> list[str]:
    """Names of the modules of :data:`SHIPPED`, its packages included, read from its folder (sorted)."""
    spec = importlib.util.find_spec(SHIPPED)
    if spec is None or not spec.submodule_search_locations:  # pragma: no cover - a broken install
        raise BundleError(f"{SHIPPED}: cannot locate the package")
    root = Path(next(iter(spec.submodule_search_locations)))
    names = []
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names.append(".".join((SHIPPED, *parts)))
    return sorted(names)


def _parents(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


def _defining_module(package: str, name: str) -> str:
    """The module that defines ``package.name`` (imported here, at bundle time, to ask its ``__module__``)."""
    try:
        mod = importlib.import_module(package)
    except ImportError as exc:
        raise BundleError(f"{package}: cannot import it to find where {name} is defined ({exc})") from None
    obj = getattr(mod, name, None)
    if obj is None:
        raise BundleError(f"{package}.{name}: no such name")
    defining = getattr(obj, "__module__", None)
    if not isinstance(defining, str) or not defining.startswith(package.split(".")[0]):
        return package  # defined in the package itself: keep its own __init__
    return defining


def _trimmed_init(package: str, names: dict[str, set[str]], full_init: EmbeddedModule) -> EmbeddedModule:
    """A generated ``__init__`` for a vendored package that imports only the names asked of it."""
    wanted = sorted(names.get(package, ()))
    lines = [
        f'"""{package}, trimmed by `resilient bundle` to the names this script uses.',
        "",
        f"The full package is not on the Robotarium testbed. {_FILTERPY_NOTICE}.",
        '"""',
        "",
    ]
    by_module: dict[str, list[str]] = {}
    for n in wanted:
        by_module.setdefault(_defining_module(package, n), []).append(n)
    if package.count(".") == 0:
        version = getattr(importlib.import_module(package), "__version__", None)
        if version:
            lines.append(f"__version__ = {version!r}")
    for mod, ns in sorted(by_module.items()):
        if mod == package:
            return full_init  # a name defined in the package's own __init__: keep it whole
        lines.append(f"from {mod} import {', '.join(ns)}")
    lines.append(f"__all__ = {wanted!r}")
    return EmbeddedModule(package, True, "generated", "\n".join(lines) + "\n")


# ----------------------------------------------------------------------------- writing


_BOOTSTRAP = '''
def _resilient_bundle_install(modules):
    """Serve the modules of ``modules`` (name -> (is_package, filename, source)) to ``import``."""
    import importlib.abc
    import importlib.util
    import linecache
    import sys

    class BundleImporter(importlib.abc.MetaPathFinder, importlib.abc.Loader):
        def find_spec(self, fullname, path=None, target=None):
            entry = modules.get(fullname)
            if entry is None:
                return None
            return importlib.util.spec_from_loader(fullname, self, origin=entry[1], is_package=entry[0])

        def create_module(self, spec):
            return None  # the default module object

        def exec_module(self, module):
            is_package, filename, text = modules[module.__spec__.name]
            source = text[1:]  # each literal starts with a newline for readability
            module.__file__ = filename
            # Tracebacks through embedded code then show its lines.
            linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
            exec(compile(source, filename, "exec"), module.__dict__)

        def get_source(self, fullname):
            return modules[fullname][2][1:]

    # First on the path: the embedded version wins over any installed copy.
    sys.meta_path.insert(0, BundleImporter())
    if sys.excepthook is sys.__excepthook__:
        import traceback

        # The built-in hook reads source lines from disk; this one asks linecache,
        # so uncaught errors inside embedded modules show their lines too.
        sys.excepthook = traceback.print_exception


_resilient_bundle_install({name})
del _resilient_bundle_install
'''


def _split_script(source: str) -> tuple[str, str]:
    """(head, rest): head ends after the last ``from __future__`` import (empty if none)."""
    tree = ast.parse(source)
    last = None
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.module == "__future__":
            last = node
    if last is None:
        return "", source
    lines = source.splitlines(True)
    end = last.end_lineno or last.lineno
    return "".join(lines[:end]), "".join(lines[end:])


def bundle_text(
    script: str | os.PathLike[str], *, libraries_file: str | os.PathLike[str] | None = None
) -> tuple[str, tuple[EmbeddedModule, ...], tuple[str, ...]]:
    """Return ``(text, modules, skipped)`` of the bundle of ``script`` without writing it.

    Raises
    ------
    BundleError
        If a module-level import cannot be satisfied on the testbed.
    """
    path = Path(script).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"script: no such file {path}")
    source = path.read_text(encoding="utf-8")
    if BUNDLE_MODULES_NAME in source:
        raise BundleError(f"script: {path.name} is already a bundle (it defines {BUNDLE_MODULES_NAME})")
    try:
        ast.parse(source, filename=str(path))
    except SyntaxError as exc:
        raise BundleError(f"script: {path.name} does not parse (line {exc.lineno}: {exc.msg})") from None
    graph = _Graph(path, testbed_import_names(str(libraries_file) if libraries_file else None))
    found = graph.closure(source, str(path), "", ())
    if any(name == SHIPPED or name.startswith(SHIPPED + ".") for name in found):
        graph.add_shipped(found)
    # Vendored packages: the real __init__ where imported as modules, a trimmed one otherwise.
    modules: dict[str, EmbeddedModule] = {}
    for name, mod in found.items():
        if name.split(".")[0] in _VENDORED and mod.is_package and name not in graph.vendored_full:
            mod = _trimmed_init(name, graph.vendored_names, mod)
        modules[name] = mod
    order = sorted(modules, key=lambda n: (n.split(".")[0] not in _INTERNAL, n.split(".")[0] in _VENDORED, n))
    ordered = tuple(modules[n] for n in order)
    head, rest = _split_script(source)
    text = _compose(path, ordered, tuple(graph.skipped), head, rest)
    return text, ordered, tuple(graph.skipped)


def _compose(path: Path, modules: Sequence[EmbeddedModule], skipped: Sequence[str], head: str, rest: str) -> str:
    from resilient import __version__

    stamp = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    out = [
        "# " + "=" * 76,
        f"# {path.name}, bundled by `resilient bundle` (resilient {__version__}, {stamp}).",
        "#",
        "# One self-contained main file for the Robotarium: the original script follows,",
        f"# unchanged, after the line {SCRIPT_MARKER!r};",
        "# the modules it imports from `resilient` (and the parts of filterpy they use) are",
        f"# embedded above it as source text in {BUNDLE_MODULES_NAME}, served by a small importer.",
        "# It needs only the testbed's packages (numpy, scipy, matplotlib) and the testbed's rps.",
        "#",
        "# Embedded modules:",
    ]
    for m in modules:
        origin = m.origin if m.origin == "generated" else _short_origin(m.origin)
        out.append(f"#   {m.name:<40s} {origin}")
    if any(m.name.split(".")[0] == "filterpy" for m in modules):
        out.append(f"# {_FILTERPY_NOTICE}")
    if skipped:
        out.append("# Not embedded (imported only inside functions this script is not expected to call):")
        out.extend(f"#   {s}" for s in skipped)
    out.append("# " + "=" * 76)
    text = "\n".join(out) + "\n"
    if head:
        text += head if head.endswith("\n") else head + "\n"
    text += "\n" + _BOOT_MARKER + "\n" + f"{BUNDLE_MODULES_NAME} = {{\n"
    for m in modules:
        filename = f"<bundle>/{m.name.replace('.', '/')}{'/__init__' if m.is_package else ''}.py"
        text += f"    # ----- {m.name} -----\n"
        text += f"    {m.name!r}: ({m.is_package!r}, {filename!r}, {string_literal(m.source)}),\n"
    text += "}\n" + _BOOTSTRAP.replace("{name}", BUNDLE_MODULES_NAME) + "\n" + SCRIPT_MARKER + "\n"
    text += rest
    return text


def _short_origin(origin: str) -> str:
    p = Path(origin)
    for anchor in ("resilient", "filterpy"):
        if anchor in p.parts:
            i = len(p.parts) - 1 - p.parts[::-1].index(anchor)
            return "/".join(p.parts[i:])
    return p.name


def bundle_script(
    script: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    name: str | None = None,
    libraries_file: str | os.PathLike[str] | None = None,
) -> BundleResult:
    """Write the bundle of ``script`` into ``out_dir`` (created) and return what it holds.

    Parameters
    ----------
    script : path-like
        The main file.
    out_dir : path-like
        Output folder; the bundle keeps the script's file name unless ``name`` is given.
    name : str, optional
        File name of the bundle.
    libraries_file : path-like, optional
        The testbed package list to check imports against (default: the shipped copy).
    """
    text, modules, skipped = bundle_text(script, libraries_file=libraries_file)
    out = Path(out_dir)
    target = out / (name or Path(script).name)
    if target.resolve() == Path(script).resolve():
        raise BundleError(f"out_dir: writing the bundle to {target} would overwrite the script")
    from resilient.method.config_io import atomic_write_text

    atomic_write_text(target, text)
    return BundleResult(path=target, modules=modules, skipped=skipped)
