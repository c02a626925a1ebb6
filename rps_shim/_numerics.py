"""Which floating-point paths numpy and its BLAS take on this machine (our addition; not in the official rps).

The same numpy release gives different last bits on different CPUs, and the
official simulator's outputs (and ours) follow them:

* ``np.dot`` of small vectors runs OpenBLAS's ``ddot``, whose kernel is
  chosen for the CPU: on AVX-512 machines it fuses each multiply-add (one
  rounding), on AVX2 machines it does not;
* numpy's vectorised ``power``, ``arctan2``, ``exp``, ``log``, ... run SIMD
  code on AVX-512 machines that rounds differently from the C library, which
  they call elsewhere (and on non-contiguous arrays everywhere).

:func:`numeric_class` names the combination, from three fixed probes: the
goldens recorded from the official simulator are kept per class
(``tests/golden/<class>/``), and a cache of computed results must not be
shared between classes.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["NUMERIC_CLASSES", "PLAIN_ENVIRONMENT", "numeric_class", "numeric_probes"]

#: The named classes: ``"plain"`` (unfused ddot, the C library's functions: AVX2 machines, where the
#: goldens were first recorded) and ``"fused"`` (fused ddot, numpy's SIMD functions: AVX-512 machines).
NUMERIC_CLASSES = ("plain", "fused")

#: Environment under which an AVX-512 machine computes as a ``"plain"`` one (read when numpy loads, so for
#: a new process): numpy's dispatch without its AVX-512 code (the feature names of numpy 2.4 and of 2.2;
#: unknown names are ignored) and OpenBLAS's Haswell kernels. How the plain goldens are checked and
#: remade on an AVX-512 machine.
PLAIN_ENVIRONMENT = {
    "NPY_DISABLE_CPU_FEATURES": " ".join((
        "X86_V4", "AVX512F", "AVX512CD", "AVX512VL", "AVX512BW", "AVX512DQ", "AVX512_SKX", "AVX512_CLX",
        "AVX512_CNL", "AVX512_ICL", "AVX512_SPR", "AVX512_KNL", "AVX512_KNM", "AVX512_FP16", "AVX512_BF16",
        "AVX512_VNNI", "AVX512_VBMI", "AVX512_VBMI2", "AVX512_IFMA", "AVX512_BITALG", "AVX512_VPOPCNTDQ",
        "AVX512_4FMAPS", "AVX512_4VNNIW",
    )),
    "OPENBLAS_CORETYPE": "Haswell",
}

# Inputs on which the two paths of each operation differ in the last bit (found by search, then fixed).
_DOT_A = (-0.5369532353602852, 0.5811181041963531)
_DOT_B = (-1.2656369792245639, 1.8671455145806186)
_POW_X = 2.20663145376062
_ATAN2_YX = (0.7567309900328292, 0.23892181594567097)


def numeric_probes() -> dict[str, bool]:
    """Each probe: whether this machine takes the AVX-512 path (``True``) or the plain one.

    ``dot_fused``: ``np.dot`` of two 2-vectors is the fused ``fma(a1, b1, a0 b0)``;
    ``simd_pow`` / ``simd_atan2``: the vectorised function differs from the C library's.
    """
    a, b = np.array(_DOT_A), np.array(_DOT_B)
    plain = (0.0 + a[0] * b[0]) + a[1] * b[1]
    x = np.full(4, _POW_X)
    y, z = np.full(4, _ATAN2_YX[0]), np.full(4, _ATAN2_YX[1])
    return {
        "dot_fused": bool(np.dot(a, b) != plain),
        "simd_pow": bool(np.power(x, 3)[0] != _POW_X**3),
        "simd_atan2": bool(np.arctan2(y, z)[0] != math.atan2(*_ATAN2_YX)),
    }


@functools.cache
def numeric_class() -> str:
    """``"plain"``, ``"fused"``, or ``"mixed-<probes>"`` for another combination (see the module docstring)."""
    probes = numeric_probes()
    if not any(probes.values()):
        return "plain"
    if all(probes.values()):
        return "fused"
    return "mixed-" + "-".join(k for k, v in probes.items() if v)
