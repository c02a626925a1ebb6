"""Which implementation computes the DoA rows of a batch: numpy, or the compiled rows of the ``fast`` extra.

Both give the same numbers, bit for bit (``tests/simulation/test_doa_kernels.py``),
so a sweep's rows never depend on which is installed. The choice is the
host's: a script's team on the testbed always runs the numpy search of
:mod:`resilient.method.detection.doa`, and numba is never imported there.
``RESILIENT_KERNEL`` (``numpy``, ``numba`` or ``auto``, the default) chooses
for :func:`resilient.simulation.batched.simulate` (numba's just-in-time rows:
a sweep worker loads numba once) and for the script teams of a dry run
(:func:`lend_to_teams`: the same rows built ahead of time by
:mod:`.doa_ahead`, so that a short run does not pay numba's load).
"""

from __future__ import annotations

import functools
import importlib.util
import logging
import os

from resilient.method.detection.doa import DoaRows

from .compiled_rows import rows_of

__all__ = ["KERNELS", "numba_available", "doa_kernel", "doa_rows", "lend_to_teams", "ahead_rows"]

#: Implementations of the batched DoA rows (``kernel=``, ``RESILIENT_KERNEL``).
KERNELS = ("numpy", "numba", "auto")
_log = logging.getLogger(__name__)


@functools.cache
def numba_available() -> bool:
    """Whether numba can be imported (looked up once per process: find_spec costs about 0.1 ms)."""
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # a module set to None in sys.modules (blocked)
        return False


def doa_kernel(kernel: str | None = None, *, auto: str | None = None) -> str:
    """The kernel to run: ``kernel``, or ``RESILIENT_KERNEL`` when None; ``auto`` resolved.

    ``auto`` is numba when it is installed (the ``fast`` extra), else numpy, unless the
    caller's ``auto`` names the kernel it means for its job; ``numba`` without numba
    installed is a ValueError naming the argument (or the variable).
    """
    name = "kernel"
    if kernel is None:
        name, kernel = "RESILIENT_KERNEL", os.environ.get("RESILIENT_KERNEL", "auto").strip().lower() or "auto"
    if kernel not in KERNELS:
        raise ValueError(f"{name}: expected one of {KERNELS}, got {kernel!r}")
    if kernel == "auto":
        return auto if auto is not None else "numba" if numba_available() else "numpy"
    if kernel == "numba" and not numba_available():
        raise ValueError(f"{name}: 'numba' needs numba installed (pip install 'resilient-robotarium[fast]')")
    return kernel


def doa_rows(kernel: str | None = None) -> DoaRows | None:
    """The ``rows=`` argument of :func:`~resilient.method.detection.doa.doa_evidence` for ``kernel``.

    None for numpy (the method's own search), the compiled rows for numba; ``kernel``
    as in :func:`doa_kernel`.
    """
    return _compiled_rows if doa_kernel(kernel) == "numba" else None


def lend_to_teams(kernel: str | None = None) -> str:
    """Lend compiled DoA rows to the script teams built from now on in this process; return what runs.

    What ``resilient run`` does before it starts a script
    (:mod:`resilient.method.host_kernels`). ``kernel`` as in
    :func:`doa_kernel`. With numba installed (``auto`` or ``numba``) the
    teams get the rows built ahead of time (:mod:`.doa_ahead`; built on the
    first run on a machine, 5-10 s, then imported in milliseconds); where
    they cannot be built, ``numba`` lends the just-in-time rows (numba's load,
    about 1 s a process, about what they save in a 60 s experiment) and
    ``auto`` keeps numpy. Every choice gives the same numbers.

    Returns
    -------
    str
        ``"numba-aot"`` (the rows built ahead of time), ``"numba"`` (numba's
        just-in-time rows) or ``"numpy"`` (nothing lent).
    """
    from resilient.method import host_kernels

    choice = doa_kernel(kernel, auto="auto")  # validated; "auto" kept to tell it from an explicit "numba"
    rows, name = None, "numpy"
    if choice == "numba" or (choice == "auto" and numba_available()):
        rows = ahead_rows(build_missing=True)
        if rows is not None:
            name = "numba-aot"
        elif choice == "numba":
            rows, name = _compiled_rows, "numba"
    host_kernels.install_doa_rows(rows)
    return name


def ahead_rows(*, build_missing: bool = False) -> DoaRows | None:
    """The DoA rows built ahead of time for this machine (:mod:`.doa_ahead`), or None.

    ``build_missing``: build them first if the cache has none (and no failed
    build is recorded); a failure is logged, not raised. Loaded once per
    process and cache folder (a miss is looked up again).
    """
    from . import doa_ahead, host_cache

    folder = host_cache.cache_dir()
    if folder in _ahead_loaded:
        return _ahead_loaded[folder]
    fn = doa_ahead.load(folder)
    if fn is None and build_missing and doa_ahead.status(folder)["state"] == "missing":
        try:
            if doa_ahead.build(folder) is not None:
                fn = doa_ahead.load(folder)
        except (RuntimeError, OSError) as exc:
            _log.warning("compiled DoA rows not built (%s); the teams search on numpy", exc)
    if fn is None:
        return None
    rows = _ahead_loaded[folder] = rows_of(fn)
    return rows


_ahead_loaded: dict[object, DoaRows] = {}


def _jit_rows(*args):
    # numba is imported on the first call only: choosing the kernel never loads it.
    from .doa_numba import doa_rows_compiled

    return doa_rows_compiled(*args)


#: numba's just-in-time rows (what a batch runs with numba installed).
_compiled_rows = rows_of(_jit_rows)
