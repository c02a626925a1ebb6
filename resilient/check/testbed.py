"""What the Robotarium testbed offers a script, shared by :mod:`resilient.check` and :mod:`resilient.bundle`.

Its limits (robots, duration, stop time), the modules of its ``rps`` (the
official V2 layout), its Python packages (``resilient/data/testbed_libraries.txt``,
a copy of the project's ``shared/testbed/libraries.txt``) and their import
names, and the reading of a script's imports that both the check and the
bundler need: which import statements run at import time, which are guarded
by ``try: ... except ImportError`` and which sit under ``if TYPE_CHECKING:``.

This module runs only here (not on the testbed).
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from functools import cache
from pathlib import Path

__all__ = [
    "TESTBED_MAX_ROBOTS",
    "TESTBED_MAX_DURATION_S",
    "TESTBED_STOP_LIMIT_S",
    "RPS_V2_MODULES",
    "BUNDLE_MODULES_NAME",
    "SHIPPED",
    "is_shipped",
    "testbed_packages",
    "testbed_import_names",
    "guarded_lines",
    "type_checking_lines",
    "body_lines",
    "module_level_nodes",
]

#: Most robots the testbed runs at once.
TESTBED_MAX_ROBOTS = 20
#: Longest experiment the testbed runs (s); about 27,000 steps of ``TIME_STEP``.
TESTBED_MAX_DURATION_S = 900.0
#: Robots stop when no command arrives within this time (s).
TESTBED_STOP_LIMIT_S = 0.5

#: Modules of the testbed's own ``rps`` (the official V2 layout), including the
#: example package an official example imports its EKF from. Our ``rps`` has
#: more (``rps.errors``, ``rps.compat``): they are not on the testbed.
RPS_V2_MODULES = frozenset(
    {
        "rps",
        "rps.robotarium",
        "rps.robotarium_abc",
        "rps.utilities",
        *(
            f"rps.utilities.{m}"
            for m in ("barrier_certificates", "controllers", "transformations", "graph", "misc", "sensors")
        ),
        "rps.examples",
        "rps.examples.state_estimation",
        "rps.examples.state_estimation.extended_kalman_filter",
        "rps.examples.state_estimation.extended_kalman_filter.uni_ekf",
    }
)

# Distribution name -> import name where they differ (for testbed_libraries.txt).
_IMPORT_NAMES = {
    "opencv-python": "cv2",
    "scikit-learn": "sklearn",
    "pyyaml": "yaml",
    "pillow": "PIL",
    "python-dateutil": "dateutil",
    "gtsam-develop": "gtsam",
    "fonttools": "fontTools",
    "pyocclient": "owncloud",
    "cuda-bindings": "cuda",
    "cuda-pathfinder": "cuda",
    "importlib-metadata": "importlib_metadata",
    "typing-extensions": "typing_extensions",
    "gym-notices": "gym_notices",
}

#: The subpackage of resilient a bundle ships to the testbed (the method); the rest are host tools.
SHIPPED = "resilient.method"


def is_shipped(module: str) -> bool:
    """Whether ``module`` (a ``resilient`` module name) travels in a bundle: :data:`SHIPPED` and its parents."""
    return module in ("resilient", SHIPPED) or module.startswith(SHIPPED + ".")


#: Name of the dict literal by which :mod:`resilient.bundle` embeds module sources.
BUNDLE_MODULES_NAME = "_RESILIENT_BUNDLE_MODULES"


# ----------------------------------------------------------------------------- packages


def _data_file() -> Path:
    return Path(__file__).parents[1] / "data" / "testbed_libraries.txt"


@cache
def testbed_packages(path: str | None = None) -> dict[str, str]:
    """Return the testbed's packages as ``{distribution name: version}``.

    Parameters
    ----------
    path : str, optional
        A ``libraries.txt`` of ``name==version`` lines; default the copy
        shipped in ``resilient/data/testbed_libraries.txt``.
    """
    text = Path(path or _data_file()).read_text(encoding="utf-8")
    out: dict[str, str] = {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        name, _, version = line.partition("==")
        out[name.strip()] = version.strip()
    return out


# Extra top-level import names some distributions install besides their own.
_EXTRA_IMPORT_NAMES = {"matplotlib": ("mpl_toolkits", "pylab"), "pyyaml": ("_yaml",), "setuptools": ("pkg_resources",)}


@cache
def testbed_import_names(path: str | None = None) -> frozenset[str]:
    """Top-level import names the testbed's packages provide (``scikit-learn`` -> ``sklearn`` ...)."""
    names = set()
    for dist in testbed_packages(path):
        key = dist.lower().replace("_", "-")
        if key in _IMPORT_NAMES:
            names.add(_IMPORT_NAMES[key])
        elif key.startswith("nvidia-"):
            names.add("nvidia")
        else:
            names.add(key.replace("-", "_"))
        names.update(_EXTRA_IMPORT_NAMES.get(key, ()))
    return frozenset(names)


def guarded_lines(tree: ast.AST) -> set[int]:
    """Line numbers of statements inside ``try`` blocks that catch ImportError (or broader)."""
    out: set[int] = set()
    catching = {"ImportError", "ModuleNotFoundError", "Exception", "BaseException"}
    for node in ast.walk(tree):
        if not isinstance(node, ast.Try):
            continue
        caught = False
        for h in node.handlers:
            if h.type is None:
                caught = True
            else:
                types = h.type.elts if isinstance(h.type, ast.Tuple) else [h.type]
                caught |= any(isinstance(t, ast.Name) and t.id in catching for t in types)
        if caught:
            out |= body_lines(node.body)
    return out


def type_checking_lines(tree: ast.AST) -> set[int]:
    """Line numbers inside ``if TYPE_CHECKING:`` blocks (never executed)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            t = node.test
            if (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
                isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
            ):
                out |= body_lines(node.body)
    return out


def body_lines(stmts: Iterable[ast.stmt]) -> set[int]:
    """Line numbers of every node inside the statements ``stmts``."""
    return {sub.lineno for stmt in stmts for sub in ast.walk(stmt) if hasattr(sub, "lineno")}


def module_level_nodes(tree: ast.Module) -> set[int]:
    """``id()`` of the import nodes executed at import time (module body, if/try/with blocks; not in defs)."""
    out: set[int] = set()

    def visit(stmts: Iterable[ast.stmt]) -> None:
        for s in stmts:
            if isinstance(s, (ast.Import, ast.ImportFrom)):
                out.add(id(s))
            elif isinstance(s, (ast.If, ast.Try, ast.With, ast.For, ast.While)):
                for field in ("body", "orelse", "finalbody"):
                    visit(getattr(s, field, None) or [])
                for h in getattr(s, "handlers", None) or []:
                    visit(h.body)

    visit(tree.body)
    return out
