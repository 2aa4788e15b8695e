"""Small linear algebra in scalars, bit for bit what the array code computed before.

The models and controllers once built 3x3 matrices and called BLAS (numba's ``@``, through
SciPy's OpenBLAS) and LAPACK (``np.linalg.solve``: ``dgesv``) a few times per 400 Hz step.
The compiled loops now do the same arithmetic on scalars, without a heap allocation, and
keep every trajectory bit-identical: each function here reproduces the expression tree the
library evaluates on this machine (OpenBLAS 0.3.x's Haswell kernels, which SciPy ships),
fused multiply-adds where it fuses. ``tests/test_physics_exact.py`` checks each one bit for
bit (the sign of zero included) against the library on random inputs.

* ``A @ v`` with ``A`` C-contiguous (``dgemv_t``): row ``i`` is
  ``0 + fma(a_i2, v_2, fma(a_i0, v_0, a_i1 v_1))`` — :func:`mv`;
* ``A.T @ v`` (``dgemv_n``) and a row ``A[i, :] @ v`` (``ddot``):
  ``0 + ((a_0 v_0 + a_1 v_1) + a_2 v_2)`` — :func:`dot`;
* ``np.linalg.solve(M, b)`` for a 3x3 ``M``: the LU factors and pivots of ``dgesv`` (taken
  once per ``M`` from SciPy's ``dgesv``, :func:`lu_factors`), then ``dgetrs``'s row swaps,
  the unit lower and the upper triangular solves by columns (``daxpy``, no fusing) with a
  division by each pivot — :func:`lu_solve`.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """``a b + c`` rounded once (LLVM's ``llvm.fma.f64``), as OpenBLAS's kernels fuse."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, inline="always")
def mv(a0, a1, a2, v0, v1, v2):
    """One component of ``A @ v`` (``A`` C-contiguous 3x3, its row ``a``), as ``dgemv_t``."""
    return 0.0 + fma(a2, v2, fma(a0, v0, a1 * v1))


@njit(cache=True, inline="always")
def dot(a0, a1, a2, v0, v1, v2):
    """One component of ``A.T @ v`` (its column ``a``) or a row's ``a @ v`` (``ddot``)."""
    return 0.0 + (a0 * v0 + a1 * v1 + a2 * v2)


@njit(cache=True)
def lu_solve(f, at, b0, b1, b2):
    """``np.linalg.solve(M, b)`` for a 3x3 ``M`` from its ``dgesv`` factors in ``f[at:at + 12]``
    (:func:`lu_factors`: ``LU`` row-major — the unit lower ``L`` below the diagonal, ``U`` on
    and above it — then the 0-based row interchanges as floats); returns ``x``'s components."""
    lu0, lu1, lu2, lu3, lu4 = f[at], f[at + 1], f[at + 2], f[at + 3], f[at + 4]
    lu5, lu6, lu7, lu8 = f[at + 5], f[at + 6], f[at + 7], f[at + 8]
    piv0, piv1 = f[at + 9], f[at + 10]
    y0, y1, y2 = b0, b1, b2
    # dlaswp: row i exchanged with row piv[i] >= i, in order
    if piv0 == 1.0:
        y0, y1 = y1, y0
    elif piv0 == 2.0:
        y0, y2 = y2, y0
    if piv1 == 2.0:
        y1, y2 = y2, y1
    # L y = P b (unit lower, by columns), then U x = y (by columns from the last)
    y1 = y1 + (-y0) * lu3
    y2 = y2 + (-y0) * lu6
    y2 = y2 + (-y1) * lu7
    x2 = y2 / lu8
    y0 = y0 + (-x2) * lu2
    y1 = y1 + (-x2) * lu5
    x1 = y1 / lu4
    y0 = y0 + (-x1) * lu1
    x0 = y0 / lu0
    return x0, x1, x2


def lu_factors(M: np.ndarray) -> np.ndarray:
    """The 12 floats :func:`lu_solve` reads: the LU factors (9, row-major) and the 0-based
    pivots (3) ``dgesv`` computes for the 3x3 ``M`` (SciPy's ``dgesv``, the routine numba's
    ``np.linalg.solve`` calls)."""
    from scipy.linalg import lapack  # numba's LAPACK is SciPy's: one library

    lu, piv, _, info = lapack.dgesv(np.asarray(M, dtype=np.float64), np.zeros(3))
    if info != 0:
        raise np.linalg.LinAlgError("singular mass matrix")
    return np.concatenate([np.ascontiguousarray(lu).reshape(9), piv.astype(np.float64)])
