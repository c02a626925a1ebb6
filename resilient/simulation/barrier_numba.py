"""The batched certificate's kernel (:mod:`resilient.simulation.barrier_kernel`) compiled by numba.

Optional (``pip install '.[fast]'``): imported only by :mod:`resilient.simulation.barrier` when numba is
installed and ``RESILIENT_KERNEL`` allows it. The compiled functions are the kernel module's own
functions, the very code objects the interpreter runs (:func:`~.barrier_kernel.bind_kernel`), each call
bound to the compiled callee; no fastmath (so no reassociation and no fused multiply-adds). Every function
but :func:`~.barrier_kernel.solve_batch` is inlined into it (numba's own inlining), so the cache holds one
compiled function: ``cache=True``, about 15 s of CPU the first time on a machine, then loaded from
``__pycache__`` (numba's import and its first load, about 0.8 s per process, are shared with the compiled
DoA rows). numba invalidates that cache when ``barrier_kernel.py`` changes, not when this module does: a
change of the options below needs the cache files (``barrier_kernel.solve_batch-*.nb?``) removed.
"""

from __future__ import annotations

from collections.abc import Callable

from numba import njit

from . import barrier_kernel

__all__ = ["solve_batch_compiled"]


def _jit(name: str, f: Callable) -> Callable:
    return njit(cache=True, nogil=True, error_model="numpy", inline="never" if name == "solve_batch" else "always")(f)


#: :func:`resilient.simulation.barrier_kernel.solve_batch`, compiled.
solve_batch_compiled = barrier_kernel.bind_kernel(barrier_kernel, barrier_kernel.KERNEL_FUNCTIONS, _jit)["solve_batch"]
